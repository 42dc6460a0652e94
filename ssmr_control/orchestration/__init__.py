"""Child processes and the commands that start nodes: bringup, soak, sample bags."""
