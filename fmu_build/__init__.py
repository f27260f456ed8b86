"""Building the FMUs: the native C twins (native), the Python FMUs' binary (python_host), the native
components' generated interfaces (interface) and the FMI 3.0 model descriptions (fmi3_description).
``build_fmus.py`` at the top of the repository is the entry point."""
