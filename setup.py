"""ament_python package `fjr`: `ros2 run fjr plant|controller|dlcc|state_publisher`."""

from glob import glob
import xml.etree.ElementTree as ET

from setuptools import find_packages, setup

package_name = 'fjr'
version = ET.parse('package.xml').getroot().findtext('version')

setup(
    name=package_name,
    version=version,
    packages=find_packages(include=['fjr_sim', 'fjr_sim.*', 'fjr_controller', 'fjr_controller.*',
                                    'fjr_dlcc', 'fjr_dlcc.*', 'fjr_ros', 'fjr_ros.*']),
    package_data={'fjr_sim': ['timed_sender.c']},  # built at first use (fjr_sim.timed_sender)
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         glob('config/*.yaml') + glob('config/*.urdf') + glob('config/*.json')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,  # timed_sender.c is read from the installed package
    maintainer='fjr developers',
    maintainer_email='fjr@example.com',
    description='Dynamic load carrying capacity of a flexible-joint robot.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'plant = fjr_sim.node:main',
            'controller = fjr_controller.node:main',
            'dlcc = fjr_dlcc.node:main',
            'dlcc_hardware = fjr_dlcc.node_hardware:main',
            'state_publisher = fjr_sim.state_publisher_node:main',
        ],
    },
)
