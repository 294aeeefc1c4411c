# docker compose -f docker/compose.yaml up -d   (from the repository root)
# The server with its SQLite database (and index file) on a named volume.
services:
  shape-server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--db", "/data/shapes.db", "--listen", "0.0.0.0:50051", "--threads", "16"]
    # Set a token for writes: put it in ./secrets/token and uncomment.
    #   command: [..., "--token-file", "/run/secrets/shape_token"]
    # secrets: [shape_token]
    ports:
      - "50051:50051"
    volumes:
      - shape-data:/data
    stop_grace_period: 40s
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "shape-client", "--server", "127.0.0.1:50051", "--timeout", "3", "stats"]
      interval: 30s
      timeout: 5s
      retries: 3
volumes:
  shape-data:
# secrets:
#   shape_token:
#     file: ./secrets/token
