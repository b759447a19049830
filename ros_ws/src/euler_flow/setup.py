from setuptools import setup

package_name = 'euler_flow'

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
        'Compressible 2D Euler flow model of the pitch-plunge-flap harvester: O-mesh, smooth JST '
        'residual, moving mesh, coloured complex-step Jacobian, tuned sparse LU, steady state'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aeroharvest-flow = euler_flow.nodes.flow_node:main',
        ],
    },
)
