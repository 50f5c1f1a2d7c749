"""Articulation: 1-DOF joints whose children ride the moving output frame."""
from .joint import ArticulatedJoint, JointUpdate, PrismaticJoint, RevoluteJoint

__all__ = ["ArticulatedJoint", "JointUpdate", "PrismaticJoint", "RevoluteJoint"]
