import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'oossim_ros'
# the version is package.xml's (one place; oossim_ros.__version__ reads the installed one)
VERSION = re.search(r'<version>([^<]+)</version>',
                    (Path(__file__).parent / 'package.xml').read_text()).group(1)
NODES = ['ft_sensor', 'satellite_dynamics', 'delay_channel', 'tdpa', 'robot_plant', 'recorder',
         'servicer_arm']

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    package_data={PACKAGE: ['ros/middleware/fastdds_profile.xml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='oossim_ros developers',
    description='Simulator of the DLR OOS-SIM on-orbit-servicing facility as a ROS 2 node graph.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [f'{n} = {PACKAGE}.ros.entry:{n}' for n in NODES] + [
            f'composed = {PACKAGE}.ros.entry:composed',
            f'analyze = {PACKAGE}.tools.analyze:main',
            f'prepare_run = {PACKAGE}.tools.prepare_run:cli',
            f'shm_clean = {PACKAGE}.ros.middleware.shm_clean:main',
            f'oossim-analyze = {PACKAGE}.tools.analyze:main'],
    },
)
