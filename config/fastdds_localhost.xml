<?xml version="1.0" encoding="UTF-8"?>
<!--
  Default Fast DDS participant profile for grasp_vision on one machine.
  Builtin transports are off; large frames go through a 16 MiB shared-memory segment and
  everything else through UDPv4 bound to the loopback interface only, so no packet leaves
  the machine and best-effort 640x480 images between processes are not lost to dropped UDP
  fragments. Selected with FASTRTPS_DEFAULT_PROFILES_FILE (the Makefile and test/conftest.py
  set it). A robot deployment brings its own DDS configuration instead.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>grasp_vision_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>grasp_vision_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="grasp_vision_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>grasp_vision_shm</transport_id>
          <transport_id>grasp_vision_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
