"""Results: plots of sensor histories."""
