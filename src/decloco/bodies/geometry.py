"""Geometry, masses and servo numbers of Revolve2 1.2.4's v1 modules (CoreV1, BrickV1, ActiveHingeV1).

Lengths in metres, masses in kg. An attachment frame has its x axis pointing out of the face;
a module attached there is first turned by its ``rotation_deg`` about that x axis.
"""

CORE_SIZE = (0.089, 0.089, 0.0603)
CORE_MASS = 0.250

BRICK_SIZE = (0.06288625, 0.06288625, 0.0603)
BRICK_MASS = 0.030

HINGE_FRAME_SIZE = (0.018, 0.053, 0.0165891)
HINGE_SERVO1_SIZE = (0.0583, 0.0512, 0.02)
HINGE_SERVO2_SIZE = (0.002, 0.053, 0.053)
HINGE_FRAME_MASS = 0.011
HINGE_SERVO1_MASS = 0.058
HINGE_SERVO2_MASS = 0.020
HINGE_MASS = HINGE_FRAME_MASS + HINGE_SERVO1_MASS + HINGE_SERVO2_MASS

# ActiveHingeV1 offsets along the attachment's x axis.
HINGE_FRAME_OFFSET = 0.04525
HINGE_SERVO_OFFSET = 0.0299
HINGE_JOINT_OFFSET = 0.0119

# Derived placements (from the attachment point), as Revolve2's builder places them.
HINGE_FRAME_CENTRE = HINGE_FRAME_SIZE[0] / 2  # frame box, fixed to the parent
HINGE_JOINT_POS = HINGE_FRAME_OFFSET / 2 + HINGE_JOINT_OFFSET  # joint axis (local y)
HINGE_SERVO1_CENTRE = HINGE_FRAME_OFFSET / 2 + HINGE_SERVO_OFFSET  # moved by the joint
HINGE_SERVO2_CENTRE = HINGE_SERVO1_CENTRE + HINGE_SERVO1_SIZE[0] / 2 + HINGE_SERVO2_SIZE[0] / 2
HINGE_CHILD_ATTACHMENT = HINGE_SERVO2_CENTRE + HINGE_SERVO2_SIZE[0] / 2

HINGE_RANGE = 1.047197551  # rad, either side of zero
HINGE_ARMATURE = 0.002
HINGE_FRICTION = 1.0
SERVO_EFFORT = 0.948013269  # N·m
SERVO_SPEED = 6.338968228  # rad/s (Revolve2 records it; its MuJoCo model does not use it)
SERVO_KP = 5.0
SERVO_KV = 0.05
