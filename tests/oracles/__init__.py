"""Independent implementations the tests hold the project's code to (each file names its source)."""
