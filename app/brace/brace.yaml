# Geometry of the 3-RRS neck brace (app/brace/kinematics.py reads it into `BraceGeometry`).
# Brace frame: origin at the shoulder ring's centre, axes as the world's (x right, y up, z forward).
# Azimuths are measured about the vertical from forward (+z) towards the right (+x).
# Defaults are of adult human scale, after the Columbia robotic neck brace: a ring resting on the
# shoulders, a ring around the jaw and the base of the skull, three legs between them.

# m, world position of the shoulder ring's centre (the head origin, between the eyes, is at 1.35 m)
origin: [0.0, 1.08, -0.03]
# m, radius of the circle through the three actuated (shoulder) joints
shoulder_radius: 0.16
# m, radius of the circle through the three spherical (head-ring) joints
head_radius: 0.11
# m, height of the head ring's plane above the shoulder ring's plane in the zero pose
head_height: 0.15
# m, height of the nominal centre of head rotation (low cervical spine) above the shoulder ring
pivot_height: 0.05
# m, each leg's axis point (where its two revolute axes meet) lies this far from the pivot,
# horizontally towards the leg's actuator; 0 makes a purely spherical mechanism without translation
axis_offset: 0.02
# deg, azimuths of the three actuated joints on the shoulder ring (front-right, back, front-left)
shoulder_angles: [60.0, 180.0, 300.0]
# deg, azimuths of the three spherical joints on the head ring (back-right, back-left, chin); the
# 60 deg twist from the actuators keeps each leg's joint direction square to its actuated axis
head_angles: [120.0, 240.0, 0.0]
# deg, length of link 1 as the arc it spans at the axis point (spherical-linkage convention):
# the angle between the actuated and the passive axis
link1_arc: 90.0
# deg, length of link 2 as an arc: the angle between the passive axis and the spherical joint's direction
link2_arc: 90.0
# m, distance of each passive (elbow) joint from its leg's axis point, along the passive axis
elbow_radius: 0.17
# +1 or -1 (no unit), which of the two possible passive axes: +1 puts the elbows up by the jaw
elbow_side: 1.0
