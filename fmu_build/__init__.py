"""Build flexfmu plants as FMI 2.0 co-simulation FMUs (pythonfmu), and the slave they run."""
