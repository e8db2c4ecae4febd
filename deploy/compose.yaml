# Redis, three Coax replicas sharing it, and nginx balancing across them.
#   docker compose -f deploy/compose.yaml up --build
#   curl localhost:8080/readyz
name: coax

x-coax: &coax
  build:
    context: ..
    dockerfile: Dockerfile
  image: coax:latest
  environment:
    COAX_BIND: 0.0.0.0:8080
    COAX_STORE: redis://redis:6379/0
    COAX_LOG_FORMAT: json
    COAX_MAX_SESSIONS: "100000"
  depends_on:
    redis:
      condition: service_healthy
  restart: unless-stopped
  # The image's HEALTHCHECK (`coax healthcheck`) applies.

services:
  redis:
    image: redis:7-bookworm
    # Append-only file, fsync every second: a Redis restart loses at most ~1 s of
    # updates (`appendfsync always` for none, at some cost in latency).
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--save", "", "--maxmemory-policy", "noeviction"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 5
    restart: unless-stopped

  coax-1: *coax
  coax-2: *coax
  coax-3: *coax

  lb:
    image: nginx:1.27-bookworm
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    ports:
      - "8080:8080"
    depends_on:
      - coax-1
      - coax-2
      - coax-3
    restart: unless-stopped

volumes:
  redis-data:
