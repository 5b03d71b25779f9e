"""The flight's figures."""
