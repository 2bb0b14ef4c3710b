"""The benchmark harness (``python -m bench.run``), its reports and studies.

Importing it imports nothing else, so a Ctrl-C while ``bench.run``'s modules load is caught
by ``bench.run`` itself (the harness imports the planners, learned ones included, as it starts).
"""
