"""Optimisers: WESS siting and sizing (:mod:`optimise.wess`), tariffs and cost models."""
