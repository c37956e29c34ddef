"""knit twin command line (`knit`) and its process supervisor."""
