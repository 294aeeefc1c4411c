# The service image: Debian 12, the same install script as the README and CI.
FROM debian:12
COPY . /src
WORKDIR /src
RUN bash scripts/install-deps.sh \
 && cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSHAPE_BUILD_TESTS=OFF -DSHAPE_BUILD_BENCHMARKS=OFF \
 && cmake --build build -j2 \
 && install -m 755 build/client/shape-client /usr/local/bin/
ENTRYPOINT ["shape-client"]
