"""Simulated 2-DOF robot and sensors on pymunk, publishing GINKO configurations."""
