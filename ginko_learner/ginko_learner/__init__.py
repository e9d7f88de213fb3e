"""Induction component of GINKO: qualitative behaviours, PLS induction and the region memory of
characteristic regions."""
