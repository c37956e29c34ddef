<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for messages of hundreds of MB between processes on one host (README "Limits"): shared memory
     only, with 512 MiB segments, so a large sample is handed over whole instead of in 64 kB UDP fragments. Nothing
     leaves the host with it (no UDP at all): do not use it across hosts. Measured with
     `knit bench limits --fastdds-profile docs/fastdds-large-shm.xml` (docs/bench/limits-fastdds-large-shm.md).
     Use: export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/docs/fastdds-large-shm.xml in every process of the graph. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_big</transport_id>
      <type>SHM</type>
      <segment_size>536870912</segment_size>
      <maxMessageSize>536870912</maxMessageSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="knit_large_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_big</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
