from glob import glob

from setuptools import find_packages, setup

package_name = "uuv_bringup"

setup(
    name=package_name,
    version="0.16.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob(package_name + "/config/*.yaml") + glob(package_name + "/config/*.json")),
        ("share/" + package_name + "/missions", glob(package_name + "/missions/*.yaml")),
    ],
    package_data={package_name: ["config/*.yaml", "config/*.json", "missions/*.yaml"]},
    entry_points={"console_scripts": ["uuv_mission_node = uuv_bringup.mission_node:main"]},
    install_requires=["setuptools", "numpy", "PyYAML", "uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner"],
    zip_safe=True,
    maintainer="UUV-USV risk-aware control maintainers",
    maintainer_email="uuv@example.org",
    description="Launcher, installed parameters and launch file of the UUV-USV risk-aware control graph.",
    license="Apache-2.0",
)
