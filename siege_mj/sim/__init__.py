"""The simulators: scene composition (the only MJCF editor and qpos writer), differential drive,
the MuJoCo and kinematic backends, domain randomization draws and frame rendering."""
