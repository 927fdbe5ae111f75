# CPU image of the GrainGrasp service. The deployment issue extends this (multi-stage, non-root,
# healthcheck, workers); it already runs the same `graingrasp serve` as `make serve`.
FROM python:3.11-slim
# Point this at a CPU-only torch wheel index to keep the image small; PyPI's default torch wheel
# for Linux carries CUDA libraries.
ARG TORCH_INDEX_URL=""
WORKDIR /app
COPY pyproject.toml README.md ./
COPY model ./model
COPY service ./service
RUN if [ -n "$TORCH_INDEX_URL" ]; then pip install --no-cache-dir torch==2.13.0 --index-url "$TORCH_INDEX_URL"; \
    else pip install --no-cache-dir torch==2.13.0; fi \
    && pip install --no-cache-dir .
ENV GRAINGRASP_HOST=0.0.0.0
EXPOSE 8000
CMD ["graingrasp", "serve"]
