<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default participant profile for the iajr environment (env.sh sets
     FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already).
     There is no ros2 daemon here, so every `ros2 topic ...` is a newcomer to the graph. Fast DDS
     sometimes loses the running participants' replies to a newcomer's first announcements; the
     newcomer then waits for their periodic announcement (default every 3 s). Announcing every
     0.5 s bounds that wait; the lease (how long a silent participant is kept) stays 10 s. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="iajr_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>10</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
