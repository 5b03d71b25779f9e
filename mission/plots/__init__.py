"""The plan's figures (PNG)."""
