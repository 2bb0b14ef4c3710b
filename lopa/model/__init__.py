"""The learned agents' model: specs and encoders, attention views, networks, fast inference, weights files."""
