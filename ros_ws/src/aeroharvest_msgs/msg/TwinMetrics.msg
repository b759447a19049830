# The digital twin's live comparison with the full model, one per window (rom_node).
std_msgs/Header header
uint64 step
float64 tau
string mode                  # free or assimilate
float64[3] error_q           # ROM - FOM: xi, alpha, delta
float64 error_v
float64 error_power
uint32 lag_windows           # FOM windows received but not yet advanced by the twin
uint32 cycles                # completed full-model cycles so far (the fields below: NaN until then)
float64 fom_alpha            # per last completed cycle: half peak-to-peak amplitudes
float64 rom_alpha
float64 fom_xi
float64 rom_xi
float64 fom_ratio_xi_alpha   # plunge-to-pitch amplitude ratio
float64 rom_ratio_xi_alpha
float64 fom_phase_xi_alpha_deg
float64 rom_phase_xi_alpha_deg
float64 fom_period
float64 rom_period
