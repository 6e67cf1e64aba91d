from setuptools import find_packages, setup

package_name = "uuv_feedback"

setup(
    name=package_name,
    version="0.16.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["config/*.yaml"]},
    install_requires=["setuptools", "numpy", "uuv_sim", "uuv_msgs_py"],
    zip_safe=True,
    maintainer="UUV-USV risk-aware control maintainers",
    maintainer_email="uuv@example.org",
    description="Saturated PD feedback law around the planned nominal trajectory, and its high-rate node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["uuv_feedback_node = uuv_feedback.feedback_node:main"]},
)
