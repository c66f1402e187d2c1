# conda env create -f environment.yml && conda activate sss-explorer
# The same environment as make setup: conda gives Python itself and pip installs the lock file, the one list of
# exact versions that was tested (refreshed by make lock), so the two can never disagree. Wheels carry every
# compiled part (VTK, Qt, Open3D, Mitsuba), which is why no conda-forge package is needed beside Python.
name: sss-explorer
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements/lock.txt
      - -e .
