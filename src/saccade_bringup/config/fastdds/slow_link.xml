<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a slow link between robot and workstation (e.g. 20 Mbit/s Wi-Fi): every writer of a
  process started with this profile sends asynchronously through one flow controller, at most
  max_bytes_per_period bytes every period_ms. Without it a 300 kB image leaves in one burst that overflows
  the link's queue; the lost fragments are repaired only at the next heartbeat, and a capture can wait
  seconds. Size it to about 80 % of the link: 20 Mbit/s = 25 000 bytes per 10 ms, so 20 000 here. It also
  keeps the 4 s lease of the nodes' own profile (a named profile replaces theirs). Use it with pairs on
  request (capture_mode on_request, capture_trigger true): a 15 Hz raw stream does not fit through it.

  Use (robot side, where the images are published; Fast DDS 2.x as in ROS 2 Jazzy):
    export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds/slow_link.xml
    export RMW_FASTRTPS_PUBLICATION_MODE=ASYNCHRONOUS
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="saccade_slow_link_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <flow_controller_descriptor_list>
          <flow_controller_descriptor>
            <name>saccade_slow_link</name>
            <scheduler>FIFO</scheduler>
            <max_bytes_per_period>20000</max_bytes_per_period>
            <period_ms>10</period_ms>
          </flow_controller_descriptor>
        </flow_controller_descriptor_list>
      </rtps>
    </participant>
    <data_writer profile_name="saccade_slow_link_writer" is_default_profile="true">
      <qos>
        <publishMode>
          <kind>ASYNCHRONOUS</kind>
          <flow_controller_name>saccade_slow_link</flow_controller_name>
        </publishMode>
      </qos>
    </data_writer>
  </profiles>
</dds>
