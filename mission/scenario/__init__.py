"""The input: the scenario file, its validation, random sites."""
