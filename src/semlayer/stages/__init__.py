"""The pipeline stages, one module each, in the paper's order.

Each stage module exposes one main function and, where backends differ, a Protocol that
backends implement (registered by name in :mod:`semlayer.registry`).
"""
