"""drake_slide.app."""
