# conda env create -f environment.yml && conda activate sss-explorer
name: sss-explorer
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy>=1.26
  - scipy>=1.11
  - numba>=0.59
  - pyvista>=0.44
  - vtk>=9.3
  - matplotlib>=3.8
  - pillow>=10
  - imageio>=2.34
  - imageio-ffmpeg>=0.5
  - tqdm>=4.66
  - pyside6>=6.6
  - qtpy>=2.4
  - pyvistaqt>=0.11
  - psygnal>=0.11
  - pyamg>=5.0
  # the notebook extra (app.notebook, examples/explore.ipynb) and what the tests run the notebook with
  - trame>=3
  - trame-vtk>=2.8
  - ipywidgets>=8
  - jupyterlab>=4
  - nbclient>=0.10
  - nbformat>=5.9
  - ipykernel>=6.29
  # the sweep extra (sss sweep on dask.distributed; Python 3.11 has tomllib, so no tomli)
  - dask>=2024.8
  - distributed>=2024.8
  - pyarrow>=15
  - pandas>=2
  - dask-jobqueue>=0.8
  - pytest>=8
  - pytest-qt>=4.4
  - mypy
  - ruff
  - pip
  - pip:
      - open3d>=0.18
      - pymeshlab>=2023.12
      - pytetwild>=0.1
      - mitsuba>=3.5
      - warp-lang>=1.5
      - import-linter>=2.0
      - pytest-xvfb>=3.0
      - pyvista[jupyter]  # PyVista's trame notebook backend (the trame-pyvista plugin since PyVista 0.48)
      - -e .
