# The image `eval-indexed-job.yaml` runs: the studio built as the README's set-up builds it,
# the repository at /ec-studio (the tasks and suites are read from there).
#
#   docker build -f server/deploy/Dockerfile -t ec-studio:latest .    # from the repository's root
FROM rust:1-bookworm
WORKDIR /ec-studio
COPY . .
RUN bash server/scripts/setup.sh \
    && cargo build --release --bin studio \
    && ln -s /ec-studio/target/release/studio /usr/local/bin/studio
