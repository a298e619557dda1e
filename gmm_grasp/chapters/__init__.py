"""What the chapters show: one module per chapter, on one style module.

The rule is the file name: notebook ``notebooks/06_success_rates.ipynb`` imports
``gmm_grasp.chapters.ch06_success_rates`` (``chXX_<stem>`` for notebook ``XX_<stem>``); there
is no registry. A chapter module holds that chapter's reports and its figures:

* a ``*_summary`` function returns a plain ``dict`` whose keys are the chapter's glue keys (the
  chapter records it with ``res.record_many``, :class:`bookbuild.results.Results`);
* a ``*_table`` function returns the :class:`pandas.DataFrame` the chapter displays, built from
  the same numbers, never from a second computation of them;
* a figure function takes plain arrays, draws on a new :class:`matplotlib.figure.Figure` and
  returns it (nothing is shown or saved here).

The algorithms live in the science layers (``model``, ``robot``, ``perception``, ``sim``,
``experiments``); what is here only arranges their outputs the way a chapter's prose, tables and
figures use them, so that a chapter's code cells read as a sequence of calls. Two modules are
shared: :mod:`~gmm_grasp.chapters.style` (the figure style, and the figures and tables that more
than one chapter shows) and :mod:`~gmm_grasp.chapters.paper` (the paper's numbers). Importing a
chapter module has no side effect; the book's kernel is configured by its executor.
"""
