from setuptools import find_packages, setup

package_name = 'knit_cli'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'PyYAML'],
    zip_safe=True,
    maintainer='knit twin team',
    maintainer_email='knit-twin@example.com',
    description='The knit command line: starts the knit twin node graph as supervised processes.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    # No setup.cfg script_dir override: `knit` lands in install/knit_cli/bin, which setup.bash puts on PATH.
    entry_points={'console_scripts': ['knit = knit_cli.main:main']},
)
