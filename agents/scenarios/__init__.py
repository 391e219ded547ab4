"""Simulated field scenarios that measure the leader-follower controllers.

`python -m agents.scenarios paper-field [--json] [--plots DIR]` and
`python -m agents.scenarios reconfigure [--json]`.
"""
