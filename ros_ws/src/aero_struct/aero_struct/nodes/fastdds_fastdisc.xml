<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default profiles of aeroharvest (FASTDDS_DEFAULT_PROFILES_FILE, set by scripts/test.sh
     and by aeroharvest cosim): participants announce every 250 ms and send 10 initial
     announcements 50 ms apart, so a late-joining participant is discovered in well under a second
     instead of ~2.7 s; writers send a heartbeat every 50 ms instead of 3 s, so a reliable writer
     learns of an acknowledgement (wait_for_all_acked, replay) in ~50 ms instead of one 3 s period. -->
<dds xmlns="http://www.eprosima.com"><profiles>
  <participant profile_name="fast_discovery" is_default_profile="true"><rtps><builtin><discovery_config>
    <leaseDuration><sec>10</sec></leaseDuration>
    <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
    <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>50000000</nanosec></period></initialAnnouncements>
  </discovery_config></builtin></rtps></participant>
  <data_writer profile_name="fast_heartbeat" is_default_profile="true"><times>
    <heartbeat_period><sec>0</sec><nanosec>50000000</nanosec></heartbeat_period>
  </times></data_writer>
</profiles></dds>
