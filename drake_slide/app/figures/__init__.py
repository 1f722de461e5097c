"""drake_slide.app.figures."""
