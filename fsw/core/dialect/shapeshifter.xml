<?xml version="1.0"?>
<!-- Shapeshifter dialect: common.xml plus the Shapeshifter's own messages and commands.
     Message ids of this dialect come from the free range 53000-53099, command ids (MAV_CMD
     entries, merged into common's enum by mavgen) from 53100-53199: no dialect shipped with
     pymavlink uses either. Enums and commands are prefixed SS_. -->
<mavlink>
  <include>common.xml</include>
  <version>1</version>
  <dialect>53</dialect>
  <enums>
    <enum name="MAV_CMD">
      <entry value="53100" name="MAV_CMD_SS_COMM_CHAIN" hasLocation="true" isDestination="true">
        <description>Comm-chain: fly to this Cobot's station of a relay chain into a cave and hold there, so that the deepest Cobot keeps its link to the Home-base through the others. The path runs along the cave's axis from a start param7 m in front of the entrance (outside, where a relay sees both the Home-base and down the tube); station k is (k - 1) x param2 along it from its start. The Cobot flies to the path's start, then (for a station inside) to the entrance and down the axis to its station, at param3, in AUTO_LOITER (Hold). Needs the vehicle flying.</description>
        <param index="1" label="Station" minValue="1" increment="1">This Cobot's place in the chain: 1 at the entrance (the path's start) ... n the deepest.</param>
        <param index="2" label="Spacing" units="m" minValue="0">Distance between consecutive stations along the path.</param>
        <param index="3" label="Altitude" units="m" minValue="0">Altitude above home of the whole route (inside: above the cave floor, which is at ground level).</param>
        <param index="4" label="Heading" units="deg" minValue="0" maxValue="360">Direction of the cave's axis from the entrance inward, clockwise from north.</param>
        <param index="5" label="Latitude">Latitude of the middle of the entrance (COMMAND_INT: degrees x 1e7 in x).</param>
        <param index="6" label="Longitude">Longitude of the middle of the entrance (COMMAND_INT: degrees x 1e7 in y).</param>
        <param index="7" label="Approach" units="m" minValue="0">How far in front of the entrance, outside, the path starts.</param>
      </entry>
    </enum>
    <enum name="SS_NODE_KIND">
      <description>Kind of process in a Shapeshifter swarm.</description>
      <entry value="0" name="SS_NODE_KIND_SIM"><description>The physics simulator (owns simulation time).</description></entry>
      <entry value="1" name="SS_NODE_KIND_COBOT"><description>A Cobot's flight software.</description></entry>
      <entry value="2" name="SS_NODE_KIND_HOMEBASE"><description>The Home-base lander and gateway.</description></entry>
    </enum>
    <enum name="SS_RADIO_ENV">
      <description>Propagation environment of a radio link (it sets the range).</description>
      <entry value="0" name="SS_RADIO_ENV_OPEN"><description>Open surface: both ends outside any cave.</description></entry>
      <entry value="1" name="SS_RADIO_ENV_CAVE"><description>At least one end inside a cave or lava tube.</description></entry>
    </enum>
    <enum name="SS_FAULT_KIND">
      <description>Kind of an injected radio-link fault.</description>
      <entry value="1" name="SS_FAULT_LOSS"><description>Frame loss: value1 percent (0..100).</description></entry>
      <entry value="2" name="SS_FAULT_LATENCY"><description>Added latency: value1 ms, value2 jitter ms (uniform +-).</description></entry>
      <entry value="3" name="SS_FAULT_BANDWIDTH"><description>Bandwidth cap: value1 bit/s.</description></entry>
      <entry value="4" name="SS_FAULT_PARTITION"><description>Partition: node_a is in group value1; links between nodes of different groups are cut (nodes without a group are in group 0).</description></entry>
      <entry value="5" name="SS_FAULT_BLACKOUT"><description>Blackout: node_a neither sends nor receives.</description></entry>
      <entry value="6" name="SS_FAULT_CORRUPTION"><description>Bit errors: value1 probability per bit (the MAVLink CRC must catch them).</description></entry>
      <entry value="7" name="SS_FAULT_DUPLICATION"><description>Duplication: value1 percent of frames delivered twice.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="53000" name="SS_NODE_STATUS">
      <description>Summary of one swarm process for supervisors (the launcher's status table), published about once per second of wall time.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of the node.</field>
      <field type="uint8_t" name="kind" enum="SS_NODE_KIND">Kind of node.</field>
      <field type="uint8_t" name="sysid">MAVLink system id of the node (0 for the simulator).</field>
      <field type="uint8_t" name="armed">1 when armed.</field>
      <field type="uint32_t" name="custom_mode">PX4 custom_mode of the node (0 if none).</field>
      <field type="float" name="altitude" units="m">Altitude above home (NaN if unknown).</field>
      <field type="int8_t" name="battery_remaining" units="%">Battery remaining, -1 if unknown.</field>
      <field type="uint16_t" name="members">Simulator: Cobots in the lockstep barrier. Others: 0.</field>
      <field type="uint32_t" name="dropped">Frames received but dropped (malformed, bad CRC, unexpected).</field>
    </message>
    <message id="53001" name="SS_RADIO_LINK">
      <description>One entry of the radio propagation table the simulator publishes on sim/links a few times per second: what the physics allows between two radio nodes. Radio nodes are numbered by MAVLink system id (Cobot K is K, the homebase 200). A pair missing from the table cannot hear each other.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of the table.</field>
      <field type="uint8_t" name="node_a">Radio node (system id) at one end.</field>
      <field type="uint8_t" name="node_b">Radio node (system id) at the other end.</field>
      <field type="uint8_t" name="los">1 when the line of sight between the ends is clear of terrain and cave walls.</field>
      <field type="uint8_t" name="environment" enum="SS_RADIO_ENV">Propagation environment of the link.</field>
      <field type="float" name="distance" units="m">Distance between the ends.</field>
      <field type="float" name="range" units="m">Range of the link in its environment (and line-of-sight state).</field>
      <field type="float" name="loss">Probability that a frame is lost, 0..1 (grows toward the edge of range).</field>
      <field type="uint32_t" name="bandwidth" units="bits/s">Bandwidth of the link.</field>
    </message>
    <message id="53002" name="SS_LINK_FAULT">
      <description>One active injected fault. The fault table on ctl/faults is the set of these frames in one put; an empty put clears every fault.</description>
      <field type="uint16_t" name="fault_id">Identifier of the fault within the table.</field>
      <field type="uint8_t" name="kind" enum="SS_FAULT_KIND">Kind of fault.</field>
      <field type="uint8_t" name="node_a">Radio node it applies to (0: every node).</field>
      <field type="uint8_t" name="node_b">With node_a, the one link node_a-node_b (0: every link of node_a).</field>
      <field type="float" name="value1">First value (see SS_FAULT_KIND).</field>
      <field type="float" name="value2">Second value (see SS_FAULT_KIND).</field>
      <field type="uint64_t" name="until_usec" units="us">Simulation time at which the fault ends (0: until cleared).</field>
    </message>
    <message id="53003" name="SS_LINK_STATS">
      <description>Statistics of one radio link as seen by one node, published with the node's status.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of the node.</field>
      <field type="uint8_t" name="node">Radio node reporting.</field>
      <field type="uint8_t" name="peer">Radio node at the other end.</field>
      <field type="uint32_t" name="sent">Frames sent toward the peer.</field>
      <field type="uint32_t" name="delivered">Frames received from the peer and accepted.</field>
      <field type="uint32_t" name="lost">Frames from the peer dropped by the link (loss, range, faults, corruption).</field>
      <field type="uint16_t" name="queued">Frames waiting in the send queue.</field>
      <field type="uint32_t" name="queue_dropped">Frames dropped because the send queue was full.</field>
      <field type="float" name="tx_rate" units="bytes/s">Bytes per second sent (simulation time).</field>
      <field type="float" name="rx_rate" units="bytes/s">Bytes per second received (simulation time).</field>
    </message>
  </messages>
</mavlink>
