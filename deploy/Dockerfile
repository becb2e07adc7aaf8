# The tuning service in a container: Debian 12, a non-root user, the job database on a volume.
#
#   docker build -f deploy/Dockerfile -t ehatune .
#   docker run -d --name ehatune -p 8080:8080 -v ehatune-data:/var/lib/ehatune ehatune
#
# The build stage runs deploy/build.sh, the script of a bare-metal install (CI runs the same
# functions of deploy/common.sh); the runtime stage installs only the run-time packages that
# deploy/common.sh lists.

FROM debian:12 AS build
WORKDIR /src
COPY . .
RUN ./deploy/build.sh /opt/ehatune

FROM debian:12-slim
COPY deploy/common.sh /tmp/ehatune-common.sh
RUN bash -c 'source /tmp/ehatune-common.sh && ehatune_install_runtime' \
 && rm -rf /tmp/ehatune-common.sh /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/ehatune \
        --shell /usr/sbin/nologin ehatune \
 && install -d -o ehatune -g ehatune -m 0700 /var/lib/ehatune
COPY --from=build /opt/ehatune/bin/ehatune /usr/local/bin/ehatune

USER ehatune
# Listen on every interface of the container; the database is /var/lib/ehatune/ehatune.db.
# Tokens: mount a file and set EHATUNE_AUTH_TOKENS to its path (README, Authentication).
ENV EHATUNE_HOST=0.0.0.0 \
    EHATUNE_PORT=8080 \
    EHATUNE_DATA_DIR=/var/lib/ehatune
VOLUME ["/var/lib/ehatune"]
EXPOSE 8080
# SIGTERM stops the running jobs between iterations and keeps them for the next start.
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD curl -fsS "http://127.0.0.1:${EHATUNE_PORT}/healthz" || exit 1
ENTRYPOINT ["/usr/local/bin/ehatune"]
CMD ["serve"]
