<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the SCalf stack: this host only, over UDPv4 on 127.0.0.1, and no shared
     memory. scripts/env.sh (and the test harness and scenario runner, through
     scalf_tools.dds_env) set FASTRTPS_DEFAULT_PROFILES_FILE to it with
     ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps takes the transports
     from here alone. With the range LOCALHOST, rmw_fastrtps (Jazzy) adds a shared-memory
     transport of its own whatever the profile says (our earlier profile declared one too), and
     that transport stalled the graph: when a new reader was matched, Fast DDS
     2.14 opened its shared-memory port inside StatefulWriter::matched_reader_add, under the
     writer's lock, and slept 333 ms in SharedMemGlobal::open_port_internal (strace -k). Every
     publish on that writer waited: a lockstep run stood still for 0.33-0.54 s whenever a
     process joined the domain, and for 2.7 s once at a SIGKILL (docs/robustness.md,
     scripts/stall_check.py). Over UDP loopback the round trip is the same (0.386 ms median
     against 0.385 ms with shared memory). The discovery and data locators are 127.0.0.1;
     initial peers are 127.0.0.1 with room for 32 participants per domain. Nothing here
     listens on another interface or on multicast.
     A participant sends its first 20 discovery announcements 100 ms apart (Fast DDS: 5), then
     one every 3 s as before. With 5, a probe started just before the sim saw the sim's
     publishers at once in 3 of 13 starts and else only at its next 3-s announcement (0.8 s
     or 3.65 s after the start, nothing between); with 20, in 12 of 12 (0.76-1.04 s). Each
     graph start of the tests waited those 3 s about half the time (docs/robustness.md,
     session 17). Only the first 2 s of each participant send more.
     -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>scalf_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="scalf_localhost" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <userTransports>
        <transport_id>scalf_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
