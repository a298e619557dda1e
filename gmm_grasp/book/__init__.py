"""Everything that knows about the book's chapters: their parameters, their results and glue
keys, the figures, the 3-D views, the chapter reports, and the ``gmm-grasp`` command line that
executes the notebooks with papermill and builds the book.

The science layers (``model``, ``robot``, ``perception``, ``sim``) never import from here.
"""
