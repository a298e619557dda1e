"""Reports of the expansion chapter(s), while they are being written; merged into
:mod:`gmm_grasp.book.reports` (which re-exports everything here) when they land."""

from __future__ import annotations
