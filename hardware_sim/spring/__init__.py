"""The chapter-5 spring station: two Allegro fingers as programmed springs (Eq. 5.37) on the WAM."""
