from setuptools import find_packages, setup

package = "knit_machine"

setup(
    name=package,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package]),
        ("share/" + package, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="knit twin team",
    maintainer_email="knit-twin@example.com",
    description="The live machine twin: virtual machine, AYAB codec and adapter, machine events -> topology growth.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": [
        "virtual_machine_node = knit_machine.virtual_machine_node:main",
        "machine_twin_node = knit_machine.machine_twin_node:main",
        "ayab_node = knit_machine.ayab_node:main",
        "fake_ayab = knit_machine.fake_firmware:main",
    ]},
)
