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
      <entry value="53101" name="MAV_CMD_SS_DOCK" hasLocation="false" isDestination="false">
        <description>Dock with another Cobot by the permanent-electromagnet docking mechanism. Role 0 (sent by a user or a mission to the Cobot that flies): this Cobot asks the partner to prepare as the base, approaches above it (the partner's position from its own telemetry over the mesh), aligns, descends, latches and verifies the dock with a lift test. Role 1 (sent by the flying partner): this Cobot is the base: landed and disarmed, it turns over onto its back, docking face up, and waits. Refused with the reason when the partner is unknown, flying, or docked already.</description>
        <param index="1" label="Partner" minValue="1" maxValue="199" increment="1">System id of the Cobot to dock with.</param>
        <param index="2" label="Role" minValue="0" maxValue="1" increment="1">0: this Cobot flies onto the partner; 1: this Cobot is the base the partner flies onto.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53102" name="MAV_CMD_SS_UNDOCK" hasLocation="false" isDestination="false">
        <description>Undock: power the docking magnets (they release), separate from the partner and, for the base, turn back onto the rotors. Either partner may be sent it; it tells the other.</description>
        <param index="1">Empty.</param>
        <param index="2">Empty.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53103" name="MAV_CMD_SS_SAMPLE" hasLocation="false" isDestination="false">
        <description>The sampler (fsw/cobot/sampler.py): take a sample where the Cobot stands (deploy the tube, vacuum with the tip seal open, seal, stow), or abort one and clear a jam. Taking one needs the Cobot landed on the ground (not on a partner or a bay, not flying); the sample records where it was taken and what the ground there was. Accepted when the sampler starts; its progress and result are in SS_SAMPLER_STATUS. As a mission item it waits, landed, until the sampler is done.</description>
        <param index="1" label="Action" minValue="0" maxValue="1" increment="1">1: take a sample; 0: abort the one under way, or clear a jammed or failed sampler.</param>
        <param index="2">Empty.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53104" name="MAV_CMD_SS_BAY_REQUEST" hasLocation="false" isDestination="false">
        <description>To the Home-base: assign a charging bay to a Cobot. Accepted with the bay's SS_BAY_STATUS (its position and heading) sent to the requester; refused when no bay is free, the Cobot holds one already (then accepted with that bay), or the bay asked for is taken.</description>
        <param index="1" label="Cobot" minValue="0" maxValue="199" increment="1">System id of the Cobot (0: the sender).</param>
        <param index="2" label="Bay" minValue="0" increment="1">The bay wanted (1..bays), 0: any free bay.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53105" name="MAV_CMD_SS_BAY_RELEASE" hasLocation="false" isDestination="false">
        <description>To the Home-base: release a bay's assignment (its charge stops). Refused while the Cobot is still latched on it.</description>
        <param index="1" label="Bay" minValue="1" increment="1">The bay.</param>
        <param index="2">Empty.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53106" name="MAV_CMD_SS_CHARGE" hasLocation="false" isDestination="false">
        <description>To the Home-base: start or stop charging the Cobot latched in a bay. Start is refused for a bay with no Cobot latched on its contacts; the power is the manager's grant (SS_BAY_STATUS).</description>
        <param index="1" label="Bay" minValue="1" increment="1">The bay.</param>
        <param index="2" label="Charge" minValue="0" maxValue="1" increment="1">1: charge; 0: stop.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53107" name="MAV_CMD_SS_LAB_RUN" hasLocation="false" isDestination="false">
        <description>To the Home-base: queue a sample the lab holds for its instruments (PIXL, the chromatograph). Each run waits for its power (SS_HOMEBASE_STATUS) and lasts its declared time; the results go to RUN_DIR/lab and to dtn://earth/science. Refused for a sample the lab does not hold or one queued already.</description>
        <param index="1" label="Cobot" minValue="1" maxValue="199" increment="1">System id of the Cobot that took the sample.</param>
        <param index="2" label="Sample" minValue="1" increment="1">The sample's number on that Cobot.</param>
        <param index="3" label="Instruments" minValue="0" maxValue="3" increment="1">Bitmask of SS_LAB_INSTRUMENT; 0: both.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53108" name="MAV_CMD_SS_GO_BAY" hasLocation="false" isDestination="false">
        <description>To a Cobot: go and dock in a charging bay. The Cobot asks the Home-base for a bay (MAV_CMD_SS_BAY_REQUEST, resent until answered), flies to the point above it, descends onto its steel plate as a precision landing, lets its magnets latch, disarms, and asks the Home-base to charge (MAV_CMD_SS_CHARGE). It hands over the sample it holds. MAV_CMD_SS_UNDOCK leaves the bay. Needs the vehicle flying.</description>
        <param index="1" label="Bay" minValue="0" increment="1">The bay wanted, 0: any.</param>
        <param index="2">Empty.</param>
        <param index="3">Empty.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
      <entry value="53109" name="MAV_CMD_SS_SAMPLE_HANDOVER" hasLocation="true" isDestination="false">
        <description>From a Cobot latched in a bay to the Home-base: the sealed sample it holds passes to the lab, with its record. Sent as COMMAND_INT (the site in x, y, z), resent until answered; a repeat of a sample the lab holds is accepted again. Refused when the Cobot is not latched in that bay.</description>
        <param index="1" label="Bay" minValue="1" increment="1">The bay the Cobot is latched in.</param>
        <param index="2" label="Sample" minValue="1" increment="1">The sample's number on the Cobot.</param>
        <param index="3" label="Ground" enum="SS_GROUND">What the ground was.</param>
        <param index="4" label="Taken" units="s">Simulation time the sample was sealed.</param>
        <param index="5" label="Latitude">Where it was taken (degE7 in x).</param>
        <param index="6" label="Longitude">Where it was taken (degE7 in y).</param>
        <param index="7" label="Altitude" units="m">Where it was taken (MSL, z).</param>
      </entry>
    </enum>
    <enum name="FAILURE_UNIT">
      <entry value="200" name="FAILURE_UNIT_SS_DOCK_LATCH">
        <description>The docking magnets' latch (MAV_CMD_INJECT_FAILURE): FAILURE_TYPE_OFF, the magnets never seat the dock (a latch fails); FAILURE_TYPE_STUCK, they hold when powered (a release fails).</description>
      </entry>
      <entry value="201" name="FAILURE_UNIT_SS_SAMPLER_TUBE">
        <description>The sampler's tube (MAV_CMD_INJECT_FAILURE): FAILURE_TYPE_STUCK, it jams where it is (the sampler goes JAMMED).</description>
      </entry>
      <entry value="202" name="FAILURE_UNIT_SS_SAMPLER_SEAL">
        <description>The sampler's tip seal: FAILURE_TYPE_OFF, it does not close (the sample is lost, the sampler goes SEAL_FAILED).</description>
      </entry>
    </enum>
    <enum name="SS_GROUND">
      <description>What the ground under a Cobot is, as the sampler's tip reads it (the world's ground map).</description>
      <entry value="0" name="SS_GROUND_NONE"><description>No ground under the tube.</description></entry>
      <entry value="1" name="SS_GROUND_PAD"><description>The Home-base's landing pad: compacted regolith.</description></entry>
      <entry value="2" name="SS_GROUND_THOLIN_SAND"><description>Tholin sand: organic haze particles settled out of the atmosphere.</description></entry>
      <entry value="3" name="SS_GROUND_WATER_ICE"><description>Water-ice bedrock, Titan's crust.</description></entry>
      <entry value="4" name="SS_GROUND_HYDROCARBON_MUD"><description>Hydrocarbon-wet mud (methane and ethane in the pores).</description></entry>
      <entry value="5" name="SS_GROUND_CRYOLAVA"><description>Cryovolcanic deposit: ammonia-water ice.</description></entry>
    </enum>
    <enum name="SS_SAMPLER_STATE">
      <description>State of a Cobot's sampler (fsw/cobot/sampler.py).</description>
      <entry value="0" name="SS_SAMPLER_STATE_STOWED"><description>Tube stowed, no sample held.</description></entry>
      <entry value="1" name="SS_SAMPLER_STATE_DEPLOYING"><description>The tube going down to the ground.</description></entry>
      <entry value="2" name="SS_SAMPLER_STATE_SAMPLING"><description>Vacuum on, the tip seal open.</description></entry>
      <entry value="3" name="SS_SAMPLER_STATE_SEALING"><description>Closing the tip seal.</description></entry>
      <entry value="4" name="SS_SAMPLER_STATE_STOWING"><description>The tube coming back.</description></entry>
      <entry value="5" name="SS_SAMPLER_STATE_HOLDING"><description>Stowed with a sealed sample, for the lab.</description></entry>
      <entry value="6" name="SS_SAMPLER_STATE_JAMMED"><description>The tube is jammed (cleared by MAV_CMD_SS_SAMPLE 0).</description></entry>
      <entry value="7" name="SS_SAMPLER_STATE_SEAL_FAILED"><description>The tip seal did not close; the sample was lost (cleared by MAV_CMD_SS_SAMPLE 0).</description></entry>
    </enum>
    <enum name="SS_BAY_STATE">
      <description>State of a Home-base charging bay.</description>
      <entry value="0" name="SS_BAY_STATE_FREE"><description>Free.</description></entry>
      <entry value="1" name="SS_BAY_STATE_ASSIGNED"><description>Assigned to a Cobot that has not latched yet.</description></entry>
      <entry value="2" name="SS_BAY_STATE_OCCUPIED"><description>A Cobot latched on its plate, not charging.</description></entry>
      <entry value="3" name="SS_BAY_STATE_CHARGING"><description>Charging the Cobot latched on it.</description></entry>
      <entry value="4" name="SS_BAY_STATE_FULL"><description>The charge ended: the Cobot's battery is full.</description></entry>
    </enum>
    <enum name="SS_LAB_INSTRUMENT" bitmask="true">
      <description>The Home-base lab's instruments.</description>
      <entry value="1" name="SS_LAB_PIXL"><description>The X-ray spectrometer (after the Mars 2020 PIXL): elements.</description></entry>
      <entry value="2" name="SS_LAB_GC"><description>The gas chromatograph: organic compounds.</description></entry>
    </enum>
    <enum name="SS_DOCK_STATE">
      <description>State of a Cobot's docking machine (fsw/cobot/docking.py).</description>
      <entry value="0" name="SS_DOCK_STATE_IDLE"><description>Not docked, not docking.</description></entry>
      <entry value="1" name="SS_DOCK_STATE_APPROACH"><description>Flying to the point above the partner.</description></entry>
      <entry value="2" name="SS_DOCK_STATE_ALIGN"><description>Holding above the partner, position and heading matched.</description></entry>
      <entry value="3" name="SS_DOCK_STATE_DESCEND"><description>Descending onto the partner.</description></entry>
      <entry value="4" name="SS_DOCK_STATE_TURN_OVER"><description>Base: turning onto its back with its rotors.</description></entry>
      <entry value="5" name="SS_DOCK_STATE_WAIT_PARTNER"><description>Base: face up, waiting for the partner's contact.</description></entry>
      <entry value="6" name="SS_DOCK_STATE_LATCH"><description>In contact; the magnets seating the faces in the funnels.</description></entry>
      <entry value="7" name="SS_DOCK_STATE_VERIFY"><description>The lift test: the flying partner lifts, the base must come along.</description></entry>
      <entry value="8" name="SS_DOCK_STATE_DOCKED"><description>Docked.</description></entry>
      <entry value="9" name="SS_DOCK_STATE_RELEASE"><description>Magnets powered, the dock opening.</description></entry>
      <entry value="10" name="SS_DOCK_STATE_SEPARATE"><description>Moving apart beyond the magnets' reach.</description></entry>
      <entry value="11" name="SS_DOCK_STATE_RIGHT"><description>Base: turning back onto its rotors.</description></entry>
    </enum>
    <enum name="SS_DOCK_ROLE">
      <description>A Cobot's part in a dock.</description>
      <entry value="0" name="SS_DOCK_ROLE_ACTIVE"><description>Flies onto the partner.</description></entry>
      <entry value="1" name="SS_DOCK_ROLE_BASE"><description>Lies on its back, docking face up, for the partner to fly onto.</description></entry>
    </enum>
    <enum name="SS_NODE_KIND">
      <description>Kind of process in a Shapeshifter swarm.</description>
      <entry value="0" name="SS_NODE_KIND_SIM"><description>The physics simulator (owns simulation time).</description></entry>
      <entry value="1" name="SS_NODE_KIND_COBOT"><description>A Cobot's flight software.</description></entry>
      <entry value="2" name="SS_NODE_KIND_HOMEBASE"><description>The Home-base lander and gateway.</description></entry>
      <entry value="3" name="SS_NODE_KIND_EARTH"><description>The Earth ground station: a DTN node across the light time, not on the MAVLink links.</description></entry>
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
    <enum name="SS_PAIR_MODE">
      <description>What a docked pair's top Cobot asks its base to do with its rotors (SS_PAIR_SETPOINT).</description>
      <entry value="0" name="SS_PAIR_MODE_IDLE"><description>Rotors off; the base disarms.</description></entry>
      <entry value="1" name="SS_PAIR_MODE_ROLL"><description>Rolling: track the body rates roll_rate (about the cylinder's axis) and yaw_rate (about the vertical) with a pure torque.</description></entry>
      <entry value="2" name="SS_PAIR_MODE_FLY"><description>Flying docked: track the attitude q with the collective thrust.</description></entry>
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
    <message id="53004" name="SS_DOCK_STATUS">
      <description>A Cobot's docking state and where it is, broadcast over the radio once a second (ground control and every Cobot in range hear it: a dock command checks its partner against it) and sent to its docking partner at 10 Hz while they dock.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of the Cobot.</field>
      <field type="int32_t" name="lat" units="degE7">Latitude of the Cobot's estimate.</field>
      <field type="int32_t" name="lon" units="degE7">Longitude of the Cobot's estimate.</field>
      <field type="int32_t" name="alt" units="mm">Altitude (MSL) of the Cobot's estimate.</field>
      <field type="float" name="joint_force" units="N">Normal load on the dock now, positive pulling the faces apart (NaN when not latched).</field>
      <field type="float" name="strength" units="N">Normal pull the engaged magnets hold.</field>
      <field type="float" name="gap" units="m">Gap to the partner's docking face (NaN when no face is within the magnets' reach).</field>
      <field type="uint8_t" name="partner">System id of the partner (0: none).</field>
      <field type="uint8_t" name="state" enum="SS_DOCK_STATE">State of the docking machine.</field>
      <field type="uint8_t" name="role" enum="SS_DOCK_ROLE">Part in the dock.</field>
      <field type="uint8_t" name="magnets_engaged">Magnets holding the dock (unpowered and seated).</field>
      <field type="uint8_t" name="retries_left">Attempts left after a failed contact, latch or lift test.</field>
      <field type="uint16_t" name="heading" units="cdeg">Heading of the Cobot's body x axis (its shell's axis), 0..35999.</field>
      <field type="uint8_t" name="landed_state" enum="MAV_LANDED_STATE">Landed state.</field>
      <field type="uint8_t" name="armed">1 when armed.</field>
    </message>
    <message id="53005" name="SS_DOCK_SENSE">
      <description>HIL: the docking face's sensors, in a step's datagram from the simulator (as HIL_SENSOR): contact switches in the funnels, the magnets' Hall sensors and the dock's load cell.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the step.</field>
      <field type="float" name="gap" units="m">Gap to the nearest facing docking face (NaN: none within reach).</field>
      <field type="float" name="lateral" units="m">Lateral misalignment of the two faces' centres.</field>
      <field type="float" name="angle" units="rad">Angle between the two faces' axes.</field>
      <field type="float" name="joint_force" units="N">Normal load on the dock, positive pulling apart (NaN: not latched).</field>
      <field type="uint8_t" name="partner">System id of the Cobot whose face is nearest (0: none).</field>
      <field type="uint8_t" name="contact">1 when the faces touch.</field>
      <field type="uint8_t" name="latched">Magnets holding a seated dock.</field>
    </message>
    <message id="53006" name="SS_PAIR_SETPOINT">
      <description>A docked pair's shared setpoint, from its top Cobot (which ground control drives) to its base, a few times a second: each Cobot computes its own rotors' share of the pair's allocation from its own IMU, so only the setpoint crosses the radio. The base holds the last one for SS_PAIR_TOUT, then idles.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since the sender booted).</field>
      <field type="uint8_t" name="mode" enum="SS_PAIR_MODE">What the pair does.</field>
      <field type="float[4]" name="q">FLY: attitude of the pair's frame (the top Cobot's FRD body) in NED, w x y z.</field>
      <field type="float" name="thrust">FLY: collective thrust, normalized as one Cobot's (0..1).</field>
      <field type="float" name="roll_rate" units="rad/s">ROLL: body rate about the cylinder's axis (the pair's x).</field>
      <field type="float" name="yaw_rate" units="rad/s">ROLL: turn rate about the vertical (down positive).</field>
      <field type="float[2]" name="trim">ROLL: the top's integrator terms (normalized torque about the axis, and turning): the base adds its own proportional terms on its own gyro, so the two never wind up against each other.</field>
    </message>
    <message id="53007" name="SS_DTN_STATUS">
      <description>A node's DTN bundle agent (fsw/dtn): its store and what it has done since it started.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="uint32_t" name="stored">Bundles in the store.</field>
      <field type="uint32_t" name="stored_bytes" units="bytes">Bytes in the store.</field>
      <field type="uint32_t" name="quota" units="bytes">The store's quota.</field>
      <field type="uint32_t" name="created">Bundles this node created.</field>
      <field type="uint32_t" name="delivered">Bundles delivered to this node's services.</field>
      <field type="uint32_t" name="forwarded">Bundles handed over to a next hop (acknowledged).</field>
      <field type="uint32_t" name="expired">Bundles deleted when their lifetime ran out.</field>
      <field type="uint32_t" name="refused">Bundles refused: the quota was full.</field>
      <field type="uint32_t" name="malformed">Frames and bundles that did not decode (dropped).</field>
      <field type="uint8_t" name="contacts">Nodes the radio reaches directly now.</field>
    </message>
    <message id="53008" name="SS_SAMPLER_STATUS">
      <description>A Cobot's sampler, once a second and at each change of state.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="uint32_t" name="sample_id">The sample under way or held (system id x 100000 + its number; 0: none).</field>
      <field type="int32_t" name="lat" units="degE7">Where the sample was taken.</field>
      <field type="int32_t" name="lon" units="degE7">Where the sample was taken.</field>
      <field type="float" name="extension">The tube's extension, 0 stowed .. 1 on the ground.</field>
      <field type="float" name="progress">The state's progress, 0 .. 1.</field>
      <field type="float" name="power" units="W">What the sampler draws.</field>
      <field type="uint16_t" name="samples">Samples started since boot.</field>
      <field type="uint8_t" name="state" enum="SS_SAMPLER_STATE">The sampler's state.</field>
      <field type="uint8_t" name="ground" enum="SS_GROUND">The ground the sample came from.</field>
    </message>
    <message id="53009" name="SS_THERMAL_STATUS">
      <description>A Cobot's thermal control, once a second: the two temperatures the thermostat reads, the heater and the too-cold condition (SS_COLD_*).</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="float" name="electronics_temp" units="degC">The electronics cavity's temperature.</field>
      <field type="float" name="battery_temp" units="degC">The battery's temperature.</field>
      <field type="float" name="heater_power" units="W">The heater's electrical power commanded.</field>
      <field type="float" name="heater_duty">The heater's duty cycle, 0 .. 1.</field>
      <field type="uint8_t" name="cold">1 while the too-cold condition holds.</field>
    </message>
    <message id="53010" name="SS_HOMEBASE_STATUS">
      <description>The Home-base's power and lab, once a second.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="float" name="supply" units="W">The MSRG's electrical power now.</field>
      <field type="float" name="loads" units="W">The fixed loads (computer, communication).</field>
      <field type="float" name="lab" units="W">The lab instruments running.</field>
      <field type="float" name="charging" units="W">Granted to the charging bays.</field>
      <field type="float" name="battery" units="W">Into the auxiliary battery (negative: out of it), at the bus.</field>
      <field type="float" name="shunt" units="W">Dumped as heat (the MSRG cannot be turned down).</field>
      <field type="float" name="battery_energy" units="Wh">Energy in the auxiliary battery.</field>
      <field type="float" name="battery_soc">The auxiliary battery's state of charge, 0 .. 1.</field>
      <field type="float" name="imbalance" units="J">The books' residual since the start: supply - loads - lab - charging - battery in + battery out - shunt.</field>
      <field type="uint8_t" name="bays">Charging bays.</field>
      <field type="uint8_t" name="bays_free">Bays free.</field>
      <field type="uint8_t" name="lab_queued">Lab runs waiting for power.</field>
      <field type="uint8_t" name="lab_running">Lab runs running.</field>
      <field type="uint8_t" name="samples_held">Samples the lab holds.</field>
    </message>
    <message id="53011" name="SS_BAY_STATUS">
      <description>One Home-base charging bay: where it is (for the Cobot that lands on it), its state and its charge. Once a second for each bay, and to a Cobot that asks for a bay.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="int32_t" name="lat" units="degE7">The plate's centre.</field>
      <field type="int32_t" name="lon" units="degE7">The plate's centre.</field>
      <field type="int32_t" name="alt" units="mm">The plate's top (MSL).</field>
      <field type="float" name="granted" units="W">The power manager's grant.</field>
      <field type="float" name="power" units="W">What the charger takes now.</field>
      <field type="float" name="current" units="A">The charger's output into the Cobot (its loads and its battery).</field>
      <field type="float" name="energy" units="J">What the charger has taken since the Cobot latched.</field>
      <field type="uint16_t" name="heading" units="cdeg">The plate's axis, where a Cobot's shell axis must lie (either way), 0..35999.</field>
      <field type="uint8_t" name="bay">The bay (1..).</field>
      <field type="uint8_t" name="state" enum="SS_BAY_STATE">The bay's state.</field>
      <field type="uint8_t" name="cobot">System id of the Cobot assigned or latched (0: none).</field>
    </message>
    <message id="53012" name="SS_BAY_SENSE">
      <description>HIL, from the simulator to the Home-base (sim/bays): what one bay's charger measures, for every bay at 10 Hz.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time.</field>
      <field type="float" name="voltage" units="V">At the contacts (NaN: open).</field>
      <field type="float" name="current" units="A">The charger's output into the Cobot (its loads and its battery).</field>
      <field type="float" name="power" units="W">The charger's input now.</field>
      <field type="float" name="wanted" units="W">The input the charger would take with no limit on its grant.</field>
      <field type="float" name="energy" units="J">The charger's input since the contacts closed.</field>
      <field type="uint8_t" name="bay">The bay (1..).</field>
      <field type="uint8_t" name="cobot">System id of the Cobot latched on the plate (0: none).</field>
      <field type="uint8_t" name="full">1 while the charge is at its cut-off current: the battery is full.</field>
    </message>
    <message id="53013" name="SS_BAY_CHARGE">
      <description>HIL, from the Home-base to the simulator (hb/chargers): the power one bay's charger may take (0: off).</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of the grant.</field>
      <field type="float" name="granted" units="W">The power the charger may take.</field>
      <field type="uint8_t" name="bay">The bay (1..).</field>
    </message>
    <message id="53014" name="SS_GROUND_SENSE">
      <description>HIL: the sampler's tip sensor, in a step's datagram while the sampler is powered: what the ground under the tube is and how far it is.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the step.</field>
      <field type="float" name="distance" units="m">From the stowed tube's tip to the ground below.</field>
      <field type="uint8_t" name="ground" enum="SS_GROUND">The ground there.</field>
    </message>
  </messages>
</mavlink>
