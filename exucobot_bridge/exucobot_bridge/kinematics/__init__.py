"""Panda kinematics: one Pinocchio wrapper, `panda_kinematics.PandaKinematics`."""
