"""drake_slide.app.commands."""
