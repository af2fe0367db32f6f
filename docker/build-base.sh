#!/usr/bin/env bash
# Builds a local Debian 12 (bookworm) base image with debootstrap + `podman import`, for machines
# that reach the Debian archive but no container registry. The result stands in for
# debian:bookworm-slim (docker/Dockerfile takes it through --build-arg BASE_IMAGE=...).
#
# Usage: docker/build-base.sh [--force] [IMAGE]      (default IMAGE: localhost/bailando-base:bookworm)
# Env:   BAILANDO_DOCKER_CACHE  scratch + .deb cache (default /var/tmp/bailando-docker)
#        DEBIAN_MIRROR          archive URL (default: this machine's own apt source for bookworm)
#        DEBIAN_SECURITY_MIRROR security archive URL (default: this machine's bookworm-security)
# Needs root (debootstrap chroots and creates device nodes) and podman.
# Exit: 0 built or already present, 1 failure, 2 bad arguments.
set -euo pipefail

force=0
image=localhost/bailando-base:bookworm
for arg in "$@"; do
  case "$arg" in
    --force) force=1 ;;
    -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "build-base: unknown option $arg" >&2; exit 2 ;;
    *) image=$arg ;;
  esac
done

cache=${BAILANDO_DOCKER_CACHE:-/var/tmp/bailando-docker}
# The archives this machine's apt already uses (after `apt-get update`), so no archive host is
# written into the project: `apt-get indextargets` lists the URI of each configured suite.
apt_source() {  # $1: suite, e.g. bookworm or bookworm-security
  apt-get indextargets --format '$(REPO_URI) $(RELEASE)' 2>/dev/null |
    awk -v suite="$1" '$2 == suite { sub(/\/$/, "", $1); print $1; exit }'
}
mirror=${DEBIAN_MIRROR:-$(apt_source bookworm)}
security_mirror=${DEBIAN_SECURITY_MIRROR:-$(apt_source bookworm-security)}
if [ -z "$mirror" ]; then
  echo "build-base: no bookworm apt source on this machine (run apt-get update, or set DEBIAN_MIRROR)" >&2
  exit 1
fi

if [ "$force" -eq 0 ] && podman image exists "$image"; then
  echo "build-base: $image already present (use --force to rebuild)"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "build-base: debootstrap needs root" >&2
  exit 1
fi

start=$(date +%s)
mkdir -p "$cache/debootstrap-debs"
rootfs=$(mktemp -d "$cache/base-rootfs.XXXXXX")
trap 'rm -rf "$rootfs"' EXIT

# minbase = Essential + apt: the same package set the official slim images start from.
# --cache-dir keeps the downloaded .debs, so a rebuild (--force) does not fetch them again.
echo "build-base: debootstrap bookworm from $mirror (log: $cache/debootstrap.log)"
if ! debootstrap --variant=minbase --cache-dir="$cache/debootstrap-debs" \
    bookworm "$rootfs" "$mirror" >"$cache/debootstrap.log" 2>&1; then
  tail -20 "$cache/debootstrap.log" >&2
  exit 1
fi

# Security and point-release updates, so `apt-get install` in image builds gets fixed packages.
{
  echo "deb $mirror bookworm main"
  echo "deb $mirror bookworm-updates main"
  if [ -n "$security_mirror" ]; then echo "deb $security_mirror bookworm-security main"; fi
} >"$rootfs/etc/apt/sources.list"

# What makes the official image "slim": documentation, man pages and translations are never
# unpacked (copyright files stay: they are the licences). Applies to every later apt-get install.
cat >"$rootfs/etc/dpkg/dpkg.cfg.d/90-container-slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
path-exclude /usr/share/lintian/*
EOF
# ...and the same for what debootstrap already unpacked.
find "$rootfs/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
find "$rootfs/usr/share/doc" -mindepth 1 -type d -empty -delete
rm -rf "$rootfs"/usr/share/man/* "$rootfs"/usr/share/info/* "$rootfs"/usr/share/lintian/*
find "$rootfs/usr/share/locale" -mindepth 1 -maxdepth 1 -not -name locale.alias -exec rm -rf {} +

# No host state in the image: package lists and caches are refetched by every build's
# `apt-get update`; the runtime provides resolv.conf/hostname; machine-id is per container.
rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/* "$rootfs"/var/log/*.log \
  "$rootfs"/var/log/apt/* "$rootfs"/debootstrap
: >"$rootfs/etc/resolv.conf"
: >"$rootfs/etc/machine-id"
echo bailando-base >"$rootfs/etc/hostname"

# --numeric-owner: ownership must be the rootfs's own uids, not names resolved on the host.
echo "build-base: importing as $image"
tar --numeric-owner --xattrs -C "$rootfs" -c . |
  podman import --quiet \
    --change 'CMD ["bash"]' \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change "LABEL org.opencontainers.image.description=\"Debian 12 minbase (debootstrap $mirror)\"" \
    --message "debootstrap --variant=minbase bookworm $mirror" \
    - "$image" >/dev/null
echo "build-base: $image built in $(($(date +%s) - start)) s" \
  "($(podman image inspect --format '{{.Size}}' "$image" | numfmt --to=si)B)"
