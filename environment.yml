# conda env create -f environment.yml: the exact versions of constraints.txt (torch first: the
# CPU wheel), then the package with its dev and export extras.
name: ergoshort
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -c constraints.txt
      - torch
      - -e .[dev,export]
