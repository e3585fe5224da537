## Head state (Rethink Robotics baxter_core_msgs)
float32 pan
bool isTurning
bool isNodding
bool isPanEnabled
