# The alternate mechanical design: no arm, no hopper; blocks slide into a channel under the base.
name: drive_over
description: The rss2015 base without arm and hopper; collects blocks by driving over them into a walled channel.
capabilities: [drive, encoders, sonars, bumpers, camera, depth, drive_over]
