# An image with the rig for the manifests beside this file. Build the rig first, on the same
# Debian release as the base image (its C library), from the repository's top folder:
#   cargo build --release
#   docker build -f examples/kubernetes/Dockerfile -t registry.example.com/rig:0.1.0 .
#   docker push registry.example.com/rig:0.1.0
FROM debian:bookworm-slim
COPY target/release/rig /usr/local/bin/rig
ENTRYPOINT []
