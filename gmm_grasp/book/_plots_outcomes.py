"""Plots of the outcomes chapter(s), while they are being written; merged into
:mod:`gmm_grasp.book.plots` (which re-exports everything here) when they land."""

from __future__ import annotations
