"""Live view (placeholder while prototyping)."""

def play(*a, **k):
    raise NotImplementedError
