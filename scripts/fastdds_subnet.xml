<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the SCalf stack on more than one host (docs/driving.md, "Two
     computers"): UDPv4 on every interface and no shared memory, for the reason given in
     scripts/fastdds_localhost.xml (shared memory stalled the lockstep graph whenever a reader
     was matched). scripts/env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to it when the shell asks
     for ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and names no profile of its own; discovery is then
     Fast DDS's default (multicast on the subnet), plus ROS_STATIC_PEERS where multicast does
     not pass. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>scalf_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="scalf_subnet" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>scalf_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
