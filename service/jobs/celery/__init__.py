"""The Celery backend (scale-out): Celery workers on a Redis broker, job records in Redis."""
