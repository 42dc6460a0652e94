"""File and message I/O: missions, bags. Kept apart from the pure core."""
