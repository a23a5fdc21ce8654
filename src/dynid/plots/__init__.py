"""Matplotlib figures (imported lazily; Agg-safe). One module per topic.

Nothing here is imported by ``import dynid``: import the submodule you need, e.g.
``from dynid.paper.filter_plots import plot_frequency_response``.
"""
