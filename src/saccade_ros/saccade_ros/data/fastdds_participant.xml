<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile every saccade node loads unless FASTRTPS_DEFAULT_PROFILES_FILE (or
  FASTDDS_DEFAULT_PROFILES_FILE) names another (saccade_ros.node.init_ros).

  Participant: a node that dies without saying goodbye (SIGKILL, a crash, a cable pulled) is forgotten
  by its peers 4 s after its last announcement instead of Fast DDS's 20 s. Until then a client still
  sees the dead node's service or action server as ready, and a request sent to it is lost (volatile
  requests are not kept for a server that appears later). The nodes' request servers wait out this
  lease after a restart (saccade_ros.request_servers_ros), so it also bounds their start-up delay.

  Service replies ("service": rmw_fastrtps's profile for every service's reply writer, action
  services included): a reply waits up to 2 s for the client's reply reader to be matched before
  rmw_fastrtps gives it up ("failed to send response (timeout)"); Fast DDS's default of 100 ms lost
  the reply to a client whose request was taken before its reply reader had been discovered.

  Everything else is Fast DDS's default.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="saccade_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>4</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="service">
      <qos>
        <reliability>
          <max_blocking_time>
            <sec>2</sec>
          </max_blocking_time>
        </reliability>
      </qos>
    </data_writer>
  </profiles>
</dds>
