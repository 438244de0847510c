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
  <enums>
    <!-- COMP_METADATA_TYPE: upstream common.xml's, for the component information protocol (395, 397). -->
    <enum name="COMP_METADATA_TYPE">
      <description>Supported component metadata types. These are used in the "general" metadata file returned by COMPONENT_METADATA to provide information about supported metadata types. The types are not used directly in MAVLink messages.</description>
      <entry value="0" name="COMP_METADATA_TYPE_GENERAL">
        <description>General information about the component. General metadata includes information about other metadata types supported by the component. Files of this type must be supported, and must be downloadable from vehicle using a MAVLink FTP URI.</description>
      </entry>
      <entry value="1" name="COMP_METADATA_TYPE_PARAMETER">
        <description>Parameter meta data.</description>
      </entry>
      <entry value="2" name="COMP_METADATA_TYPE_COMMANDS">
        <description>Meta data that specifies which commands and command parameters the vehicle supports. (WIP)</description>
      </entry>
      <entry value="3" name="COMP_METADATA_TYPE_PERIPHERALS">
        <description>Meta data that specifies external non-MAVLink peripherals.</description>
      </entry>
      <entry value="4" name="COMP_METADATA_TYPE_EVENTS">
        <description>Meta data for the events interface.</description>
      </entry>
      <entry value="5" name="COMP_METADATA_TYPE_ACTUATORS">
        <description>Meta data for actuator configuration (motors, servos and vehicle geometry) and testing.</description>
      </entry>
    </enum>
  </enums>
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
    <!--
      COMPONENT_INFORMATION (395, deprecated upstream) and COMPONENT_METADATA (397): the component
      information protocol, which QGroundControl and MAVSDK's component_metadata plugin use to fetch
      parameter metadata over MAVLink FTP. Upstream definitions and field order, so CRC_EXTRA is 0
      and 182 (checked in tests/mavlink).
    -->
    <message id="395" name="COMPONENT_INFORMATION">
      <description>Component information message, which may be requested using MAV_CMD_REQUEST_MESSAGE.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot).</field>
      <field type="uint32_t" name="general_metadata_file_crc">CRC32 of the general metadata file (general_metadata_uri).</field>
      <field type="char[100]" name="general_metadata_uri">MAVLink FTP URI for the general metadata file (COMP_METADATA_TYPE_GENERAL), which may be compressed with xz.</field>
      <field type="uint32_t" name="peripherals_metadata_file_crc">CRC32 of peripherals metadata file (peripherals_metadata_uri).</field>
      <field type="char[100]" name="peripherals_metadata_uri">(Optional) MAVLink FTP URI for the peripherals metadata file (COMP_METADATA_TYPE_PERIPHERALS), which may be compressed with xz.</field>
    </message>
    <message id="397" name="COMPONENT_METADATA">
      <description>Component metadata message, which may be requested using MAV_CMD_REQUEST_MESSAGE. This contains the MAVLink FTP URI and CRC for the component's general metadata file.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot).</field>
      <field type="uint32_t" name="file_crc">CRC32 of the general metadata file.</field>
      <field type="char[100]" name="uri">MAVLink FTP URI for the general metadata file (COMP_METADATA_TYPE_GENERAL), which may be compressed with xz.</field>
    </message>
  </messages>
</mavlink>
