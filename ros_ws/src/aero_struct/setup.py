from setuptools import setup

package_name = 'aero_struct'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name, package_name + '.nodes'],
    package_data={package_name + '.nodes': ['fastdds_fastdisc.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='aeroharvest developers',
    maintainer_email='aeroharvest@example.com',
    description=(
        'Structure, piezoelectric transducer and strip-theory aerodynamics of the '
        'pitch-plunge-flap harvester; the coupled full model, stability and time marching'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aeroharvest-structure = aero_struct.nodes.structure_node:main',
        ],
    },
)
