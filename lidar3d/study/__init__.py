"""The 2D-vs-3D person detection study (thesis chapter 6): late fusion and the study report."""
