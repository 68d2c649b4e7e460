# deploy/Dockerfile — shoald on Debian 12 in two stages: the build (compilers, -dev
# packages, npm for the front-end libraries) and a runtime with only the shared
# libraries, the install of `make install PREFIX=/opt/shoal` and an unprivileged user.
#   docker build -f deploy/Dockerfile -t shoal .
#   docker run --rm -v shoal-data:/var/lib/shoal shoal token create --role operator --name ops
#   docker run -d --name shoal -p 127.0.0.1:8080:8080 -p 127.0.0.1:8081:8081 \
#       -v shoal-data:/var/lib/shoal shoal
# shoald binds beyond loopback only once the database holds a token: the first line
# makes one (printed once). Options go after the image name (shoald --help) or in
# SHOAL_* variables; the database lives in the volume. Logs go to stderr: docker logs.
FROM debian:12 AS build
RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential pkg-config \
      libjansson-dev libmicrohttpd-dev libsqlite3-dev libwebsockets-dev nodejs npm \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# the pinned front-end libraries first, so that a source change reuses this layer
COPY package.json package-lock.json ./
RUN npm ci --omit=dev --no-audit --no-fund --loglevel=error
COPY . .
RUN make -j"$(nproc)" all web && make install PREFIX=/opt/shoal DESTDIR=/out

FROM debian:12
RUN apt-get update \
 && apt-get install -y --no-install-recommends libmicrohttpd12 libjansson4 libsqlite3-0 libwebsockets17 \
 && rm -rf /var/lib/apt/lists/*
RUN useradd --system --user-group --home-dir /var/lib/shoal --shell /usr/sbin/nologin shoal \
 && install -d -o shoal -g shoal -m 0750 /var/lib/shoal
COPY --from=build /out/opt/shoal /opt/shoal
USER shoal
WORKDIR /var/lib/shoal
# every interface of the container; the published ports decide who reaches them
ENV SHOAL_BIND=0.0.0.0 SHOAL_DB=/var/lib/shoal/shoal.db
VOLUME /var/lib/shoal
EXPOSE 8080 8081
# bash alone (no curl in the image): the status line of GET /api/health
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /api/health HTTP/1.0\\r\\n\\r\\n' >&3 && head -n 1 <&3 | grep -q ' 200 '"]
ENTRYPOINT ["/opt/shoal/bin/shoald"]
