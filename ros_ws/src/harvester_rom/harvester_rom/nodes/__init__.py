"""ROS 2 adapter of harvester_rom: rom_node, the live digital twin."""
