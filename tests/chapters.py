"""What the tests expect of the book's chapters, written once for the notebook and build tests."""

#: The chapters that calibrate a camera from Table 1 (and so declare the lens and the acceptance
#: radius): a book-wide lens override must reach exactly these.
CAMERA_CHAPTERS = frozenset(
    {
        "01_data",
        "03_conditioning",
        "04_expansion",
        "05_simulation",
        "06_success_rates",
        "07_failure_deviation",
        "08_beyond",
    }
)
