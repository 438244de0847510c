<?xml version="1.0"?>
<!--
  mavfc dialect: the pinned common.xml (with standard.xml and minimal.xml beside it, because mavgen
  resolves <include> relative to this file) plus the few messages the pinned common lacks but
  QGroundControl / MAVSDK ask for.

  The pinned copies come from pymavlink 2.4.50 (pymavlink/dialects/v20/). Update them together and
  keep the hashes in README.md beside this file in step.
-->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <messages>
    <!--
      PROTOCOL_VERSION (300): upstream common.xml defines it, pymavlink 2.4.50's copy does not.
      QGroundControl 4.x requests it (REQUEST_MESSAGE 300) and falls back to MAVLink 1 without it.
      Field order and types are upstream's, so CRC_EXTRA is 217 (checked in tests/mavlink).
    -->
    <message id="300" name="PROTOCOL_VERSION">
      <description>Version and capability of protocol version. This message can be requested with MAV_CMD_REQUEST_MESSAGE and is used as part of the handshaking to establish which MAVLink version should be used on the network.</description>
      <field type="uint16_t" name="version">Currently active MAVLink version number * 100: v1.0 is 100, v2.0 is 200, etc.</field>
      <field type="uint16_t" name="min_version">Minimum MAVLink version supported</field>
      <field type="uint16_t" name="max_version">Maximum MAVLink version supported (set to the same value as version by default)</field>
      <field type="uint8_t[8]" name="spec_version_hash">The first 8 bytes (not characters printed in hex!) of the git hash.</field>
      <field type="uint8_t[8]" name="library_version_hash">The first 8 bytes (not characters printed in hex!) of the git hash.</field>
    </message>
  </messages>
</mavlink>
