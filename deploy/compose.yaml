# PostgreSQL and three replicas of `ehatune serve` behind one port (nginx on 8080), the same
# settings as deploy/k8s/ (README, "Many machines"):
#   EHATUNE_DB_PASSWORD=... docker compose -f deploy/compose.yaml up -d --build
# The tokens file: deploy/tokens (one bearer token per line; create it first).
name: ehatune

x-replica: &replica
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  image: ehatune:latest
  command: ["serve", "--config", "/etc/ehatune/ehatune.conf"]
  environment: &replica-env
    PGPASSWORD: ${EHATUNE_DB_PASSWORD:?set EHATUNE_DB_PASSWORD}
  configs:
    - source: ehatune-conf
      target: /etc/ehatune/ehatune.conf
  secrets:
    - source: tokens
      target: /etc/ehatune/secret/tokens
  depends_on:
    postgres:
      condition: service_healthy
  # SIGTERM stops each running job between two iterations and leaves it to another replica.
  stop_grace_period: 120s
  restart: unless-stopped

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: ehatune
      POSTGRES_DB: ehatune
      POSTGRES_PASSWORD: ${EHATUNE_DB_PASSWORD:?set EHATUNE_DB_PASSWORD}
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "ehatune", "-d", "ehatune"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  replica-1:
    <<: *replica
    environment:
      <<: *replica-env
      EHATUNE_REPLICA_ID: replica-1
  replica-2:
    <<: *replica
    environment:
      <<: *replica-env
      EHATUNE_REPLICA_ID: replica-2
  replica-3:
    <<: *replica
    environment:
      <<: *replica-env
      EHATUNE_REPLICA_ID: replica-3

  # One port for all replicas: any of them answers every request (round robin; a replica whose
  # /readyz fails is passed over after a failed request).
  front:
    image: nginx:1.22
    ports:
      - "8080:8080"
    configs:
      - source: nginx-conf
        target: /etc/nginx/conf.d/default.conf
    depends_on:
      - replica-1
      - replica-2
      - replica-3
    restart: unless-stopped

configs:
  ehatune-conf:
    content: |
      host = 0.0.0.0
      port = 8080
      threads = 2
      max-running-jobs = 2
      queue-limit = 1000
      db = postgresql://ehatune@postgres:5432/ehatune
      checkpoint-every = 1
      retention = 180d
      lease-seconds = 15
      auth-tokens = /etc/ehatune/secret/tokens
  nginx-conf:
    content: |
      upstream ehatune {
        server replica-1:8080 max_fails=1 fail_timeout=5s;
        server replica-2:8080 max_fails=1 fail_timeout=5s;
        server replica-3:8080 max_fails=1 fail_timeout=5s;
      }
      server {
        listen 8080;
        client_max_body_size 1m;
        location / {
          proxy_pass http://ehatune;
          proxy_http_version 1.1;
          proxy_set_header Connection "";
          proxy_set_header Host $$host;
          # Event streams (/v1/jobs/{id}/events) are long answers, sent as they come.
          proxy_buffering off;
          proxy_read_timeout 1h;
          proxy_next_upstream error timeout http_503;
        }
      }

secrets:
  tokens:
    file: ./tokens

volumes:
  postgres-data:
