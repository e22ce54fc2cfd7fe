<?xml version="1.0"?>
<!-- Shapeshifter dialect: common.xml plus the Shapeshifter's own messages.
     Message ids of this dialect come from the free range 53000-53099 (no dialect shipped with
     pymavlink uses it); enums are prefixed SS_. -->
<mavlink>
  <include>common.xml</include>
  <version>1</version>
  <dialect>53</dialect>
  <enums>
    <enum name="SS_NODE_KIND">
      <description>Kind of process in a Shapeshifter swarm.</description>
      <entry value="0" name="SS_NODE_KIND_SIM"><description>The physics simulator (owns simulation time).</description></entry>
      <entry value="1" name="SS_NODE_KIND_COBOT"><description>A Cobot's flight software.</description></entry>
      <entry value="2" name="SS_NODE_KIND_HOMEBASE"><description>The Home-base lander and gateway.</description></entry>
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
  </messages>
</mavlink>
