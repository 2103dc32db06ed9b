"""The run engine: one place where every protocol runs.

A protocol declares (rig/protocols/: parameters, layout, body, summary); the engine
runs it on an assembled rig (rig/run_session.py), publishes events to subscribers
(events.py, delivery.py) and takes pause, resume and stop from a handle (control.py,
handle.py). docs/engine.md describes the whole.
"""
