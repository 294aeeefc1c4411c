# docker compose -f docker/compose.yaml up -d   (from the repository root)
# The server with its SQLite database (and index file) on a named volume, and its token from
# a secret. Make the token once (the folder is git-ignored):
#   mkdir -p docker/secrets && openssl rand -hex 32 > docker/secrets/shape_token
# Clients send it: shape-client --token-file docker/secrets/shape_token ...
services:
  shape-server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--db", "/data/shapes.db", "--listen", "0.0.0.0:50051",
              "--token-file", "/run/secrets/shape_token"]
    secrets: [shape_token]
    ports:
      - "50051:50051"
    volumes:
      - shape-data:/data
    # --grace is 30 s: in-flight calls finish or are cancelled before the index is saved.
    stop_grace_period: 45s
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "shape-client", "--server", "127.0.0.1:50051", "--timeout", "3", "stats"]
      interval: 30s
      timeout: 5s
      retries: 3
volumes:
  shape-data:
secrets:
  shape_token:
    file: ./secrets/shape_token
