"""Setuptools description of the ament_python package ``apf_dwa_planner``."""

from glob import glob
import os

from setuptools import find_packages
from setuptools import setup

package_name = 'apf_dwa_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/apf_dwa_msgs_notes',
         [path for path in glob('apf_dwa_msgs_notes/*') if os.path.isfile(path)]),
        ('share/' + package_name + '/maps', glob('apf_dwa_planner/tools/data/*')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/rviz', glob('rviz/*.rviz')),
    ],
    package_data={'apf_dwa_planner.tools': ['data/*.yaml', 'data/*.pgm']},
    # numpy: every array of the core. scipy: the exact distance transform of maps
    # (scipy.ndimage.distance_transform_edt), compiled and kept up by scipy rather than
    # written again here. pyyaml: configuration and map YAML files. Pillow: the PGM, PNG and
    # BMP images of map_server maps (the tools' --map), read and written by a maintained
    # codec; map_server's rules for the pixels stay ours (tools/map_io.py).
    install_requires=['setuptools', 'numpy', 'scipy', 'pyyaml', 'pillow'],
    extras_require={
        'plot': ['matplotlib'],
        'test': ['pytest', 'hypothesis', 'pyyaml'],
    },
    zip_safe=True,
    maintainer='apf_dwa_planner maintainers',
    maintainer_email='maintainer@example.com',
    description=(
        'Improved artificial potential field planner (Hu et al. 2019) with DWA-style '
        'local-minimum escape and path shortening, as a ROS 2 Jazzy node.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'planner = apf_dwa_planner.ros.node:main',
            'apf-dwa-plan = apf_dwa_planner.tools.cli:main',
            'demo = apf_dwa_planner.tools.demo:main',
            'map_publisher = apf_dwa_planner.tools.map_publisher:main',
        ],
    },
)
