<?xml version="1.0"?>
<!--
  svquad MAVLink dialect: the movable extension plates of the structure-varying
  quadrotor as first-class MAVLink citizens.

  One file serves every consumer: the Rust build (mavlink-bindgen, through the
  svquad-dialect crate), pymavlink's mavgen (tests/python/conftest.py) and
  MAVSDK's MavlinkDirect.load_custom_xml (which ignores the include).
  The include is resolved beside this file by both generators, so common.xml,
  standard.xml and minimal.xml (vendored, unchanged, in
  dialect/mavlink-definitions/) are copied next to it before generating.

  Conventions used below:
  - Body frame is FRD (x forward, y right, z down).
  - EP1 slides along body y: positive toward the right (+y FRD).
  - EP2 slides along body x: positive forward (+x FRD).
  - Plate positions are measured from the centred (neutral) position; each plate
    travels between mechanical stops at -r_max and +r_max (0.15 m by default).
-->
<mavlink>
  <include>common.xml</include>
  <enums>
    <enum name="PLATE_MODE">
      <description>How the vehicle drives its two extension plates (EP1, EP2).</description>
      <entry value="0" name="PLATE_MODE_MANUAL">
        <description>The plates follow the setpoints given by PLATE_SETPOINT or MAV_CMD_DO_SET_PLATES.</description>
      </entry>
      <entry value="1" name="PLATE_MODE_ASSIST">
        <description>The plates follow the attitude controller's demand (plate-assisted attitude control); client setpoints are stored but not followed.</description>
      </entry>
      <entry value="2" name="PLATE_MODE_LOCKED">
        <description>The plates are driven to and held at the retracted (neutral) position; client setpoints are stored but not followed.</description>
      </entry>
    </enum>
    <enum name="PLATE_STATUS_FLAGS" bitmask="true">
      <description>State bits of the extension plates, reported in PLATE_STATUS.flags.</description>
      <entry value="1" name="PLATE_STATUS_FLAGS_EP1_AT_STOP">
        <description>EP1 rests against one of its mechanical stops (|ep1_pos| = r_max).</description>
      </entry>
      <entry value="2" name="PLATE_STATUS_FLAGS_EP2_AT_STOP">
        <description>EP2 rests against one of its mechanical stops (|ep2_pos| = r_max).</description>
      </entry>
      <entry value="4" name="PLATE_STATUS_FLAGS_EP1_STUCK">
        <description>EP1 is stuck (an injected failure): it stays where it stuck whatever its setpoint.</description>
      </entry>
      <entry value="8" name="PLATE_STATUS_FLAGS_EP2_STUCK">
        <description>EP2 is stuck (an injected failure): it stays where it stuck whatever its setpoint.</description>
      </entry>
    </enum>
    <enum name="FAILURE_UNIT">
      <entry value="150" name="FAILURE_UNIT_SVQUAD_PLATE">
        <description>An extension plate, for MAV_CMD_INJECT_FAILURE (instance 1 = EP1, 2 = EP2, 0 = both). FAILURE_TYPE_STUCK holds the plate where it is; FAILURE_TYPE_OK frees it.</description>
      </entry>
    </enum>
    <enum name="MAV_CMD">
      <entry value="46100" name="MAV_CMD_DO_SET_PLATES" hasLocation="false" isDestination="false">
        <description>Set the extension plate setpoints and/or the plate mode. Accepted as COMMAND_LONG, as COMMAND_INT and as a mission item (a DO command, applied when the item is reached). ACCEPTED when applied; DENIED, with nothing changed, if any given value is outside the plate travel or not a valid mode. NaN leaves the corresponding value unchanged. EP1 positive is toward the body's right (+y FRD), EP2 positive is forward (+x FRD).</description>
        <param index="1" label="EP1" units="m">EP1 position setpoint, from the neutral position, positive toward the body's right (+y FRD). Must lie within the travel (+/- r_max). NaN: keep the current setpoint.</param>
        <param index="2" label="EP2" units="m">EP2 position setpoint, from the neutral position, positive forward (+x FRD). Must lie within the travel (+/- r_max). NaN: keep the current setpoint.</param>
        <param index="3" label="Mode" enum="PLATE_MODE">Plate mode to switch to. NaN: keep the current mode.</param>
        <param index="4" reserved="true"/>
        <param index="5" reserved="true"/>
        <param index="6" reserved="true"/>
        <param index="7" reserved="true"/>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="53100" name="PLATE_STATUS">
      <description>State of the two extension plates and the resulting mass properties of the vehicle. Streamed by the vehicle (10 Hz by default; SET_MESSAGE_INTERVAL changes the rate, MAV_CMD_REQUEST_MESSAGE sends one at once).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (simulation time since boot).</field>
      <field type="float" name="ep1_pos" units="m">EP1 position from the neutral position, positive toward the body's right (+y FRD).</field>
      <field type="float" name="ep2_pos" units="m">EP2 position from the neutral position, positive forward (+x FRD).</field>
      <field type="float" name="ep1_vel" units="m/s">EP1 velocity along its travel, positive toward the body's right (+y FRD).</field>
      <field type="float" name="ep2_vel" units="m/s">EP2 velocity along its travel, positive forward (+x FRD).</field>
      <field type="float" name="ep1_setpoint" units="m">EP1 position setpoint currently followed (in ASSIST or LOCKED mode: the demand computed by the vehicle).</field>
      <field type="float" name="ep2_setpoint" units="m">EP2 position setpoint currently followed (in ASSIST or LOCKED mode: the demand computed by the vehicle).</field>
      <field type="float" name="ep1_force">EP1 actuator force along its travel [N], positive toward the body's right (+y FRD).</field>
      <field type="float" name="ep2_force">EP2 actuator force along its travel [N], positive forward (+x FRD).</field>
      <field type="float" name="com_x" units="m">Centre of mass of the whole vehicle, x (forward) in the body FRD frame, relative to the geometric centre.</field>
      <field type="float" name="com_y" units="m">Centre of mass of the whole vehicle, y (right) in the body FRD frame, relative to the geometric centre.</field>
      <field type="float" name="ixx">Moment of inertia of the whole vehicle about the body x axis through its centre of mass [kg.m^2].</field>
      <field type="float" name="iyy">Moment of inertia of the whole vehicle about the body y axis through its centre of mass [kg.m^2].</field>
      <field type="float" name="izz">Moment of inertia of the whole vehicle about the body z axis through its centre of mass [kg.m^2].</field>
      <field type="uint8_t" name="mode" enum="PLATE_MODE">Current plate mode.</field>
      <field type="uint8_t" name="flags" enum="PLATE_STATUS_FLAGS" display="bitmask">Plate state bits.</field>
    </message>
    <message id="53101" name="PLATE_SETPOINT">
      <description>Set the extension plate setpoints and/or the plate mode (the message form of MAV_CMD_DO_SET_PLATES, for streaming). There is no acknowledgement: the result shows in PLATE_STATUS. Non-finite or out-of-travel values are not applied and a STATUSTEXT says why.</description>
      <field type="uint8_t" name="target_system">System ID.</field>
      <field type="uint8_t" name="target_component">Component ID.</field>
      <field type="float" name="ep1" units="m">EP1 position setpoint, from the neutral position, positive toward the body's right (+y FRD). NaN: keep the current setpoint.</field>
      <field type="float" name="ep2" units="m">EP2 position setpoint, from the neutral position, positive forward (+x FRD). NaN: keep the current setpoint.</field>
      <field type="uint8_t" name="mode">Plate mode to switch to, a PLATE_MODE value; 255: keep the current mode. (Deliberately not declared as an enum field, so that decoders that reject unknown enum values still accept 255.)</field>
    </message>
  </messages>
</mavlink>
