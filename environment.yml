# Same pins as the Makefile / pyproject.toml. torch first: the CPU wheel.
name: ergoshort
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - numpy==2.4.6
      - scipy==1.17.1
      - shapely==2.2.0
      - pillow==13.0.0
      - matplotlib==3.11.2
      - tqdm==4.70.1
      - safetensors==0.8.0
      - transformers==5.27.0
      - accelerate==1.16.0
      - pytest==9.2.0
      - pytest-xdist==3.8.0
      - hypothesis==6.170.40
      - jupytext==1.19.7
      - papermill==2.7.0
      - nbval==0.11.0
      - ipykernel==6.29.5
      - ipywidgets==8.1.9
      - ezdxf==1.4.5
      - ifcopenshell==0.9.0.post1
      - -e .
