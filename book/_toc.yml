# Each `chapters/<stem>` entry is the papermill-executed copy of notebooks/<stem>.ipynb.
format: jb-book
root: intro
parts:
  - caption: The replication
    chapters:
      - file: chapters/01_data
      - file: chapters/02_em
      - file: chapters/03_conditioning
      - file: chapters/05_simulation
  - caption: Back matter
    chapters:
      - file: errata
      - file: bibliography
