<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default participant profile for the tests (FASTDDS_DEFAULT_PROFILES_FILE, set by
     scripts/test.sh): announce every 250 ms and send 10 initial announcements 50 ms apart, so a
     late-joining participant is discovered in well under a second instead of ~2.7 s. -->
<dds xmlns="http://www.eprosima.com"><profiles>
  <participant profile_name="fast_discovery" is_default_profile="true"><rtps><builtin><discovery_config>
    <leaseDuration><sec>10</sec></leaseDuration>
    <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
    <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>50000000</nanosec></period></initialAnnouncements>
  </discovery_config></builtin></rtps></participant>
</profiles></dds>
