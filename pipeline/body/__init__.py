"""Body models: loading SMPL-H / SMPL-X files, forward kinematics and skinning, marker sets."""
