"""Vehicle hardware: the interface behaviours use, a simulator and real GNSS input."""
