"""Collect a Hydra sweep of ``pipeline.stages.train``: discover its jobs, tabulate them, draw them.

``discover`` reads the sweep directory and gives every job a status, ``tables`` builds the
per-job table and its markdown, ``figure`` draws the sweep; ``pipeline.tools.aggregate`` is the
command line over them.
"""
