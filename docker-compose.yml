# GrainGrasp on one or more machines: Redis (broker, result backend and job records, with an
# append-only file), the API (HTTP and gRPC, stateless in this mode) and Celery workers.
#
#   cp .env.example .env
#   docker compose up -d --build
#   docker compose up -d --scale worker=4           # more worker containers
#   docker compose --profile flower up -d           # Flower, Celery's web monitor, on :5555
#
# Each worker container runs GRAINGRASP_WORKER_CONCURRENCY processes with cores / processes torch
# threads each; keep processes x threads <= the cores the container may use.

x-graingrasp: &graingrasp
  image: graingrasp:${GRAINGRASP_VERSION:-latest}
  env_file: .env
  environment:
    GRAINGRASP_BROKER_URL: redis://redis:6379/0
  restart: unless-stopped
  depends_on:
    redis:
      condition: service_healthy

services:
  redis:
    image: redis:7.4-alpine
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--save", "300 1"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    <<: *graingrasp
    build:
      context: .
    command: ["graingrasp", "serve", "--host", "0.0.0.0"]
    ports:
      - "${GRAINGRASP_HTTP_PUBLISH:-8000}:8000"
      - "${GRAINGRASP_GRPC_PUBLISH:-50051}:50051"
    healthcheck:
      test: ["CMD", "graingrasp", "health"]
      interval: 15s
      timeout: 5s
      start_period: 60s
      retries: 3

  worker:
    <<: *graingrasp
    command: ["graingrasp", "worker"]
    environment:
      GRAINGRASP_BROKER_URL: redis://redis:6379/0
      GRAINGRASP_WORKERS: ${GRAINGRASP_WORKER_CONCURRENCY:-2}
    # A job ends at its next iteration on SIGTERM's warm shutdown; give it that long.
    stop_grace_period: 30s
    healthcheck:
      test: ["CMD", "graingrasp", "health", "--worker"]
      interval: 15s
      timeout: 5s
      start_period: 90s
      retries: 3

  flower:
    image: mher/flower:2.0
    profiles: ["flower"]
    environment:
      CELERY_BROKER_URL: redis://redis:6379/0
      FLOWER_PORT: "5555"
    ports:
      - "${GRAINGRASP_FLOWER_PUBLISH:-5555}:5555"
    depends_on:
      redis:
        condition: service_healthy

volumes:
  redis-data:
