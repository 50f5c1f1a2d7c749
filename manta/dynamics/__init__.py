"""Rigid-body (and, later, joint-space) equations of motion and the integrators."""
