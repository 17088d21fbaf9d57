"""Built-in arms: the velocity-controlled arm (ch. 4; sim, and MoveIt Servo over rosbridge) and the Sawyer and
LBR iiwa (ch. 1; straight Cartesian wrist moves from their own kinematics, sim and real over rosbridge)."""
