# All tactile pads of a hand at one instant.
std_msgs/Header header
TactilePad[] pads
