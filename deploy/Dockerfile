# asyncscan center / agent / router / scene tool, CPU only.
#   docker build -f deploy/Dockerfile -t asyncscan:latest .      (from the repository root)
#   docker run --rm asyncscan:latest --help
# The image's entrypoint is the `asyncscan` console script: the container command is its arguments
# (e.g. `center ...`, `agent ...`, `router ...`, `scene generate ...`). Health checks live in
# compose.yaml.
#
# Two stages: the first builds a virtual environment with the pinned CPU torch and the package (not
# editable, no test extras); the second is a slim Python with only open3d's runtime libraries, that
# venv and an unprivileged user. No source tree, tests or build tools end up in the image.

# ---------------------------------------------------------------------------- build
FROM python:3.11-slim-bookworm AS build

ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
COPY pyproject.toml README.md ./
COPY protocol ./protocol
COPY center ./center
COPY agent ./agent
COPY sim_agents ./sim_agents
COPY asyncscan ./asyncscan

# The CPU wheel of torch comes first, from PyTorch's CPU index (torch from PyPI on Linux pulls several
# GB of CUDA libraries); the package's own `torch==2.13.0` pin is then already satisfied.
RUN python -m venv /opt/asyncscan/.venv \
 && /opt/asyncscan/.venv/bin/pip install "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu \
 && /opt/asyncscan/.venv/bin/pip install . \
 && /opt/asyncscan/.venv/bin/asyncscan --help > /dev/null

# ---------------------------------------------------------------------------- runtime
FROM python:3.11-slim-bookworm

# libusb-1.0-0 and libgomp1: runtime libraries of open3d.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 \
 && rm -rf /var/lib/apt/lists/*

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    VIRTUAL_ENV=/opt/asyncscan/.venv \
    PATH=/opt/asyncscan/.venv/bin:$PATH

# An unprivileged user owns its home and the data folders; the venv stays root's, read-only to it.
RUN groupadd --system --gid 10001 asyncscan \
 && useradd --system --uid 10001 --gid asyncscan --home-dir /opt/asyncscan --shell /usr/sbin/nologin asyncscan \
 && mkdir -p /opt/asyncscan /data /var/lib/asyncscan \
 && chown asyncscan:asyncscan /opt/asyncscan /data /var/lib/asyncscan

COPY --from=build /opt/asyncscan/.venv /opt/asyncscan/.venv
WORKDIR /opt/asyncscan
USER asyncscan

# /data: scenes (shared volume); /var/lib/asyncscan: the center's mission output.
VOLUME ["/data", "/var/lib/asyncscan"]
EXPOSE 8000

ENTRYPOINT ["asyncscan"]
CMD ["--help"]
