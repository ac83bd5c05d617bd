# Gait asked for by the operator (teleop, scenarios). The gait FSM decides whether it is safe.

uint8 STAND = 0
uint8 TROT = 1
uint8 FLYING_TROT = 2
uint8 AUTO = 3                     # choose trot / flying trot by speed and conditions (§2.3.4)

std_msgs/Header header             # stamp: time of the request
uint8 gait                         # one of the constants above [-]
