# The sisl role image, built from what `cargo build --release` left in target/release: no base image
# (none can be pulled here). The C runtime the binaries link (glibc's libc, libm, the loader, and
# libgcc_s) is not copied: docker-compose.yml mounts the host's read-only, the same files the
# binaries were linked against on this host.
FROM scratch
COPY target/release/sisl target/release/sisl-skill-trainer target/release/sisl-learner target/release/sisl-actor target/release/sisl-bridge /bin/
WORKDIR /work
ENTRYPOINT ["/bin/sisl"]
