"""The body fit: the body-model interface, Anny behind it, the staged fit, the pipeline."""
