# The parameters of the one build of the book that the tests share (tests/conftest.py `built_book`),
# also used by the second build of the two-builds test and by the CLI tests that rebuild a copy of it.
#
# They shrink the experiments' sizes (seeds, trials, sample counts, the physical executor) so the
# shared build costs about 100 CPU-seconds instead of the default book's 200, and they change the
# lens book-wide, so the same build shows that a book-wide parameter reaches every chapter that
# calibrates a camera (tests/book/test_build.py). Every chapter, page, figure and glued number is
# still built; only their sizes differ. The default book is what `make book` builds.
n_seeds: 4                           # Monte Carlo seeds (chapters 4, 6, 7, 8; defaults 80-200)
executor: kinematic                  # the shown single runs of chapters 4 and 6 (default: physical)
n_agreement: 4                       # chapter 6: trials replayed physically (default 80)
n_compare_trials: 4                  # chapter 5: trials decided both ways (default 60)
capture_directions: 2                # chapter 5: directions per capture offset (default 12)
detection_grid: 2                    # chapter 5: blocks per side of the detection grid (default 4)
n_seeds_efficiency: 2                # chapter 8: seeds of the sample-efficiency curve (default 10)
n_seeds_sensitivity: 4               # chapter 8: seeds per point of the sensitivity sweeps (default 40)
sample_counts: [0, 3, 6, 10, 20, 30] # chapter 8: the counts its prose quotes (default: 14 counts)
focal_length_mm: 12                  # the lens, book-wide (default 8 mm)
n_seeds_demonstrations: 2            # chapter 8: seeds of the noisy-demonstration sweep (default 20)
guide_errors_mm: [0.0, 5.0]          # chapter 8: the guiding errors swept (default 5 values)
population_size: 20                  # chapter 9: ABC-SMC particles per generation (default 100)
generations: 1                       # chapter 9: ABC-SMC generations after the prior's (default 3)
inverse_population_size: 12          # chapter 9: the inverse question's particles (default 40)
inverse_generations: 1               # chapter 9: its generations (default 2)
recovery_population_size: 12         # chapter 9: the recovery check's particles (default 60)
n_predictive: 8                      # chapter 9: worlds drawn per posterior (default 40)
n_workers: 1                         # chapters 8, 9: one Dask worker each, so the two run side by side (default 0: one per core, each chapter alone)
