<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>harvester_rom</name>
  <version>0.1.0</version>
  <description>Nonlinear reduced model of the coupled harvester: biorthonormal eigenbasis, mode selection by structural share and frequency, matrix-free reduced tensors, reduced march, projection and orbit shape</description>
  <maintainer email="aeroharvest@example.com">aeroharvest developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>aero_struct</exec_depend>
  <exec_depend>euler_flow</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
