"""The smooth coverage path: B-splines, the least-squares optimisation and its independent
verification.
"""
