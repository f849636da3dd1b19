<?xml version="1.0" encoding="UTF-8" ?>
<!-- Skyforge QoS profiles (Fast DDS 2.9). Every process loads this file; code names profiles,
     never QoS values. Measured rationale in ../../../shared/DDS-NOTES.md and docs/DDS.md:
     - transitions: RELIABLE + KEEP_ALL with a bounded writer window (back-pressure, not
       unbounded memory), 10 ms heartbeats, 1 s max blocking time;
     - weights and stage: RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1, so a late-joining actor
       gets the current ones at once; big-sample history bounded to one;
     - stats: BEST_EFFORT + KEEP_LAST 1 (monitoring; a lost sample is replaced by the next);
     - transports: UDPv4 with 4 MiB buffers, restricted to loopback for one host
       (skyforge_local) or on every interface (skyforge_lan, skyforge_ds_client); shared memory
       (16 MiB segment, 4096-message port queue) only in skyforge_local_shm, for benchmarks.
       Why no profile a run restarts processes in has shared memory: docs/DDS.md, "A restarted
       process that cannot reach its peers". -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>skyforge_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>skyforge_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <!-- UDPv4 on every interface, for skyforge_lan and skyforge_ds_client (several hosts).
           To pin one NIC, add <interfaceWhiteList><address>NIC_IP</address>
           <address>127.0.0.1</address></interfaceWhiteList> here, in the host's own copy of this
           file: without 127.0.0.1 the processes of one host never discover each other
           (measured, netns_multihost); see docs/DEPLOY.md. -->
      <transport_descriptor>
        <transport_id>skyforge_udp_lan</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <!-- One host: UDP over loopback only. Fast DDS 2.9's shared-memory transport cannot survive
         a SIGKILLed process that is restarted (its peers keep writing into the port segment the
         restarted process replaced; docs/DDS.md), and restarting killed processes is how a
         Skyforge run recovers; loopback UDP carried 3.9 M transitions/s against 4.0 M/s. -->
    <participant profile_name="skyforge_local" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skyforge_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- One host over shared memory (plus UDP loopback): what skyforge_local was before
         2026-12-18. For benchmarks and runs whose processes are never killed: after a SIGKILL
         and restart, its peers may never reach the restarted process again. -->
    <participant profile_name="skyforge_local_shm">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skyforge_shm</transport_id>
          <transport_id>skyforge_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- UDP over loopback only, under its older name (the same transports as skyforge_local
         now; kept so scripts that name it go on working). -->
    <participant profile_name="skyforge_udp_only">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skyforge_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Several hosts, simple (multicast) discovery: UDPv4 on all interfaces, between the
         processes of one host too (no shared memory: see the file's head). Needs multicast 239.255.0.1 between the
         hosts. Where there is none, set ROS_DISCOVERY_SERVER=SERVER_IP:PORT: that turns this
         profile into a discovery-server client (measured), or use skyforge_ds_client. See
         docs/DEPLOY.md. -->
    <participant profile_name="skyforge_lan">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skyforge_udp_lan</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Several hosts, Fast DDS discovery server: every process is a CLIENT of the server
         started by deploy/discovery_server.sh (`fastdds discovery -i 0`, whose GUID prefix is
         the one below). Change the address (and port) to the server host's; for server id N
         the third prefix byte is N in hex. Unlike the SIMPLE profiles, a CLIENT profile's
         server list is NOT replaced by $ROS_DISCOVERY_SERVER (measured; docs/DEPLOY.md).
         If skyforge_udp_lan is pinned to a NIC, this address must be on that NIC's network:
         a server address outside the whitelist makes the process abort (Fast DDS 2.9). -->
    <participant profile_name="skyforge_ds_client">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skyforge_udp_lan</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>127.0.0.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Data-sharing is off in every profile. Fast DDS 2.9 turns it on by itself for the bounded
         types (SampleRequest and the three stats types), each writer then keeps a
         /dev/shm/fast_datasharing_* segment that no one removes when its process is SIGKILLed
         (and `fastdds shm clean` does not know them); those messages are a few hundred bytes,
         so the shared-memory transport carries them as fast. See docs/DDS.md. -->
    <data_writer profile_name="transitions_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="transitions_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <!-- Generous on purpose: with Fast DDS 2.9, once a KEEP_ALL reader hits
               max_samples_per_instance the samples it rejects were never re-delivered in our
               tests (the stream wedged at exactly the limit even after the reader drained).
               Back-pressure therefore comes from the writer window, not from these limits;
               see docs/DDS.md. -->
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="latched_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- The ROS 2 mirrors (ros2 option: rt/skyforge/<topic>, common/dds/include/skyforge/dds/topics.h):
         reliable and transient local, which every ROS 2 subscription matches (a volatile
         writer would not match @foxglove/ros2's transient-local readers), keep last 10; the
         latched topics keep the newest sample only, as their originals. Written only while a
         reader is matched; KEEP_LAST never blocks the writer. -->
    <data_writer profile_name="ros2_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_writer profile_name="ros2_latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_writer profile_name="stats_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="stats_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- skyforge_monitor echo and record modes on the reliable data topics (transitions, episodes,
         sample requests and batches, priorities): best effort, so an observer can never hold
         back a writer's reliable window; it may miss samples under load, never slow the run. -->
    <data_reader profile_name="observer_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
  </profiles>
</dds>
