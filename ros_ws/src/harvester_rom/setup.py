from setuptools import setup

package_name = 'harvester_rom'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name, package_name + '.nodes'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='aeroharvest developers',
    maintainer_email='aeroharvest@example.com',
    description=(
        'Nonlinear reduced model of the coupled harvester: biorthonormal eigenbasis, mode selection, '
        'matrix-free reduced tensors, reduced march, projection and orbit shape; rom_node, the live twin'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aeroharvest-rom = harvester_rom.nodes.rom_node:main',
        ],
    },
)
