# conda/mamba environment (Binder builds this file): everything to run the notebooks
name: hyperseed-nb
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy
  - scipy
  - xarray
  - numba
  - dask
  - distributed
  - pandas
  - imageio
  - imageio-ffmpeg
  - netcdf4
  - matplotlib
  - pyvista
  - vtk
  - trame
  - trame-vtk
  - trame-vuetify
  - trame-pyvista
  - pillow
  - ipywidgets
  - jupyterlab
  - jupyter-server-proxy
  - tqdm
  - pip
  - pip:
      - -e .[all]   # the trame-pyvista / trame-vtklocal bridges come from PyPI
