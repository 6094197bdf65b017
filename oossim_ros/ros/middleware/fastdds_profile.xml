<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS defaults of the oossim_ros nodes (used unless FASTRTPS_DEFAULT_PROFILES_FILE
     or FASTDDS_DEFAULT_PROFILES_FILE names a profile of your own).
     A reliable writer re-sends a sample a reader missed only once that reader answers a
     heartbeat. Fast DDS's default period, 3 s, is longer than a node waits at exit for
     its last samples to be acknowledged (middleware/acks.py); 50 ms costs no lockstep
     steps/s. Why, and when to delete: fastdds_profile.py. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="oossim_ros_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
