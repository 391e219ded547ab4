"""Vehicle behaviours (robot tractor, manned tractor, charging station) as state machines."""
