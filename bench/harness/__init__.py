"""The harness behind ``python -m bench.run``: options, fingerprints, workers, rows on disk, scoring."""
