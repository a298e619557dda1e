"""The book's build tool: executes the chapter notebooks with papermill in kernels it sets up
(:mod:`~bookbuild.kernel`), re-executes only the chapters whose inputs changed
(:mod:`~bookbuild.cache`), builds the HTML with Jupyter Book, and is the ``gmm-grasp`` command
(:mod:`~bookbuild.pipeline`). It imports nothing of the science: what it knows of the project
(kernel, library packages, folders, headline numbers) is declared in ``[tool.bookbuild]``
(:mod:`~bookbuild.config`).

Why no workflow engine carries the task graph and the cache (weighed, not adopted):

* snakemake (as showyourwork uses it) brings ~30 runtime dependencies into the lock, and its
  rules are files at fixed paths with re-run triggers on mtime, parameters and the rule's own
  code; the dependencies that matter here -- the library modules a chapter's kernel actually
  loaded, the chapters it reads discovered from glue references, parameters scoped per chapter --
  would be input functions reading our own records, i.e. this code plus a Snakefile.
* doit has no dependencies and fits better (``file_dep``, ``calc_dep`` for dynamic
  dependencies, ``uptodate`` callables); it would replace the manifest and the scheduling loop
  (~150 lines), but not staging (a chapter's notebook and results moved into place together
  under a lock, SIGTERM clean-up, stale folders swept), the per-reason "why it runs again"
  report, the check that outputs are intact, or the kernel's module record -- and its own
  database and fork-based parallel runner would be a second definition of "stale" beside ours.

So the graph (:func:`~bookbuild.cache.dependency_graph`) and the fingerprints stay by hand, small
and tested; everything else is papermill, nbclient, Jupyter Book and the standard library.
"""
