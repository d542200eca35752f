"""Neighbour-search sizes, kept free of numba so that case checks can use them cheaply."""

# Verlet skin as a fraction of the kernel support 2h: the list holds pairs within 2h (1 + SKIN_FRACTION)
SKIN_FRACTION = 0.1


def search_radius(h: float) -> float:
    """Radius of the neighbour search (support plus skin) [m]."""
    return 2.0 * h * (1.0 + SKIN_FRACTION)
