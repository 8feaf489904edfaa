"""Code style and shape checks run by `make lint` (and by `make test` as its first suite)."""
