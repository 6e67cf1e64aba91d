from setuptools import find_packages, setup

package_name = "uuv_msgs_py"

setup(
    name=package_name,
    version="0.16.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["config/*.yaml"]},
    install_requires=["setuptools", "numpy", "rosbags", "mcap", "PyYAML", "foxglove-sdk"],
    zip_safe=True,
    maintainer="UUV-USV risk-aware control maintainers",
    maintainer_email="uuv@example.org",
    description="Interface contract of the UUV-USV suite: topic names, QoS, state/plan/command conversions to standard messages, MCAP bag record, replay and read.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["uuv_recorder = uuv_msgs_py.recorder_node:main", "uuv_player = uuv_msgs_py.player_node:main"]},
)
