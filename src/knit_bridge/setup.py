from setuptools import find_packages, setup

package_name = 'knit_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='knit twin',
    maintainer_email='knit-twin@example.com',
    description='Rerun bridge, MCAP recorder/player and bag2rrd for the knit twin',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'rerun_node = knit_bridge.rerun_node:main',
            'recorder_node = knit_bridge.recorder_node:main',
            'thin_node = knit_bridge.thin_node:main',
            'player_node = knit_bridge.replay:main',
            'bag2rrd = knit_bridge.bag2rrd:main',
            'bag_recover = knit_bridge.bag_recover:main',
        ],
    },
)
