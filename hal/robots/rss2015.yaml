# The RSS 2015 Grand Challenge robot (Team 6 design document; figures from shared/reference/ROBOT.md).
name: rss2015
description: Square base with a 2-DOF arm and gripper, a hopper that stacks a 3x2 tower, sonars, bumpers and an RGB-D camera.
capabilities: [drive, encoders, sonars, bumpers, camera, depth, arm, gripper, hopper]
