"""drake_slide.app.bench."""
