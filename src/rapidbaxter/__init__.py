"""rapidbaxter: rapid prototyping of demo scenarios on the Rethink Baxter."""

__version__ = "0.1.0"
