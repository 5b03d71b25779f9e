"""smoothcover's planning library.

scenario -> world map -> ordering -> spline -> timing -> outputs.
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
