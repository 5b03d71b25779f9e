"""What every stage shares: errors, frames, geodesy, exact geometry, atomic outputs, strict JSON,
how commands end.
"""
