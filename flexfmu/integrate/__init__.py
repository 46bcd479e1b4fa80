"""Time integration of the multibody DAE behind one interface."""
