from setuptools import setup

package_name = 'analysis'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name, package_name + '.nodes', package_name + '.recording'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='aeroharvest developers',
    maintainer_email='aeroharvest@example.com',
    description='Limit-cycle measurement, studies, plots and the aeroharvest command line',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aeroharvest = analysis.cli:main',
            'aeroharvest-recorder = analysis.nodes.recorder:main',
        ],
    },
)
