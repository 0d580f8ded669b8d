"""The planning model: scenario types and files, the path encoding, the vectorised cost, the
potential field and the problem that joins them. It reads airspace and terrain; nothing here
knows about optimizers."""
