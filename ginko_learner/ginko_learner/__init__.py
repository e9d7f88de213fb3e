"""GINKO's induction component."""
