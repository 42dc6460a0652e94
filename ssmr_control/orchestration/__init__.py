"""Child processes and the commands that start nodes: bringup, discovery."""
