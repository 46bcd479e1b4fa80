"""From a scene to results: the plant, its sensors, the simulation driver."""
