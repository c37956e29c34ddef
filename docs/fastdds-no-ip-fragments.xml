<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for links with packet loss (README "Across hosts"): UDP datagrams of at most 1400 bytes, so a
     large sample is cut into RTPS fragments (each acknowledged and resent on its own by a reliable writer) instead of
     IP fragments (one lost frame loses the whole datagram). Shared memory is kept for nodes on the same host.
     Use: export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/docs/fastdds-no-ip-fragments.xml on every host. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_below_mtu</transport_id>
      <type>UDPv4</type>
      <maxMessageSize>1400</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="knit_no_ip_fragments" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm</transport_id>
        <transport_id>udp_below_mtu</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
