"""Equations of motion: rigid bodies (rigid_body), joint trees (articulated), the Tether
coupling (tether) and the integrators."""
