"""The Django project and the farm's own records (the ground floor)."""
