# asyncscan center / agent / scene tool, CPU only.
#   docker build -f deploy/Dockerfile -t asyncscan:latest .      (from the repository root)
#   docker run --rm asyncscan:latest --help
# The image's entrypoint is the `asyncscan` console script: the container command is its arguments
# (e.g. `center ...`, `agent ...`, `scene generate ...`). Health checks live in docker-compose.yml.
FROM python:3.11-slim-bookworm

# libusb-1.0-0 and libgomp1: runtime libraries of open3d. Installed here as root so that
# scripts/install.sh finds them and does not try sudo.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 \
 && rm -rf /var/lib/apt/lists/*

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# An unprivileged user owns the code, the virtual environment and the data folders.
RUN groupadd --system --gid 10001 asyncscan \
 && useradd --system --uid 10001 --gid asyncscan --home-dir /opt/asyncscan --shell /usr/sbin/nologin asyncscan \
 && mkdir -p /opt/asyncscan /data /var/lib/asyncscan \
 && chown asyncscan:asyncscan /opt/asyncscan /data /var/lib/asyncscan

WORKDIR /opt/asyncscan
COPY --chown=asyncscan:asyncscan . /opt/asyncscan
USER asyncscan

# The CPU wheel of torch comes first, from PyTorch's CPU index (torch from PyPI on Linux pulls
# several GB of CUDA libraries); scripts/install.sh then reuses this .venv, finds torch==2.13.0
# satisfied, and runs `pip install -e ".[test]"`.
RUN rm -rf .venv \
 && python3 -m venv .venv \
 && .venv/bin/python -m pip install "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu \
 && bash scripts/install.sh

ENV VIRTUAL_ENV=/opt/asyncscan/.venv \
    PATH=/opt/asyncscan/.venv/bin:$PATH

# /data: scenes (shared volume); /var/lib/asyncscan: the center's mission output.
VOLUME ["/data", "/var/lib/asyncscan"]
EXPOSE 8000

ENTRYPOINT ["asyncscan"]
CMD ["--help"]
