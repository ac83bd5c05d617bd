<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the SCalf stack (scripts/env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to
     it while ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST, the default). That range alone only
     keeps discovery on this host (no multicast, localhost initial peers): rmw_fastrtps still
     binds the discovery and data ports on 0.0.0.0, reachable from the network (measured with
     ss). Here the UDP transport listens on 127.0.0.1 only; shared memory as by default. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>scalf_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>scalf_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="scalf_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>scalf_shm</transport_id>
        <transport_id>scalf_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
