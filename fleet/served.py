"""The application as `python -m fleet.server` serves it: fleet.asgi's, with Python's
garbage collector set for a server that runs for months.

Everything loaded at start-up (Django, the models, numpy, pyproj) lives as long as
the process, yet each full collection walked all of it: under 100 vehicles at 5 Hz
a full collection stopped a server process for 60 ms, and a middle one for up to
17 ms, a live map's worst delays (bench/live.py with gc.callbacks). Frozen, the
start-up objects are out of the collector's way; and a collection after every
50,000 new container objects instead of 700 keeps the short-lived ones of each
report (its dicts, lists, a model instance) from starting one every few reports.
"""

import gc

from fleet.asgi import application

gc.freeze()
gc.set_threshold(50_000, 20, 20)

__all__ = ["application"]
