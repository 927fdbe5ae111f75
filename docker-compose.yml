# The deployment issue adds redis, Celery workers and flower; this runs the API alone.
services:
  api:
    build: .
    ports:
      - "8000:8000"
    environment:
      GRAINGRASP_MANO_MODEL: ${GRAINGRASP_MANO_MODEL:-builtin}
