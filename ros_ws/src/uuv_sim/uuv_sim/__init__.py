"""The UUV–USV plant: model, uncertainty, scenarios, integration (ROS-free core) and the simulator node."""
