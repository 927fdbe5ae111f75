# syntax=docker/dockerfile:1
# The GrainGrasp service on CPU: one image for the API (`graingrasp serve`) and the Celery workers
# (`graingrasp worker`). Multi-stage: the build stage installs into a virtualenv, the final stage
# copies only that virtualenv (no compilers, no pip cache) and runs as an unprivileged user.

ARG PYTHON_IMAGE=python:3.11-slim-bookworm

FROM ${PYTHON_IMAGE} AS build
# PyPI's default torch wheel for Linux carries CUDA (gigabytes); the CPU index has the small one.
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python -m venv /opt/graingrasp
ENV PATH=/opt/graingrasp/bin:$PATH
RUN pip install torch==2.13.0 --index-url "${TORCH_INDEX_URL}"
WORKDIR /src
COPY pyproject.toml README.md ./
COPY model ./model
COPY service ./service
RUN pip install . \
    && find /opt/graingrasp -name '__pycache__' -type d -prune -exec rm -rf {} +

FROM ${PYTHON_IMAGE}
LABEL org.opencontainers.image.title="graingrasp" \
      org.opencontainers.image.description="GrainGrasp as a service: per-fingertip contact maps and DCoG grasps" \
      org.opencontainers.image.licenses="Apache-2.0"
RUN groupadd --system --gid 10001 graingrasp \
    && useradd --system --uid 10001 --gid graingrasp --home-dir /home/graingrasp --create-home graingrasp \
    && mkdir -p /data && chown graingrasp:graingrasp /data
COPY --from=build /opt/graingrasp /opt/graingrasp
ENV PATH=/opt/graingrasp/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    GRAINGRASP_HOST=0.0.0.0 \
    GRAINGRASP_JOB_STORE=/data/jobs.sqlite3 \
    MPLCONFIGDIR=/tmp/matplotlib
USER 10001:10001
WORKDIR /home/graingrasp
VOLUME ["/data"]
EXPOSE 8000 50051
# The worker service overrides this with `graingrasp health --worker`.
HEALTHCHECK --interval=15s --timeout=5s --start-period=60s --retries=3 CMD ["graingrasp", "health"]
CMD ["graingrasp", "serve"]
