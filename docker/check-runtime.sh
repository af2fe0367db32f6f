#!/bin/sh
# Checks a runtime image (run inside it): every shared library of the binaries resolves, the web
# page and its three.js are where the server looks by default, and LibTorch's BLAS/LAPACK resolve to OpenMP OpenBLAS, not the reference BLAS (~20x slower) or the
# pthread flavour (which would fight LibTorch's OpenMP threads). Exit 0 ok, 1 a check failed.
# POSIX sh: the runtime image has no bash guarantee beyond Debian's Essential set.
set -eu

status=0
for binary in /usr/local/bin/bailando-server /usr/local/bin/bailando-client /usr/local/bin/bailando; do
  if [ ! -x "$binary" ]; then
    echo "check-runtime: $binary missing" >&2
    status=1
    continue
  fi
  missing=$(ldd "$binary" | grep 'not found' || true)
  if [ -n "$missing" ]; then
    echo "check-runtime: $binary has unresolved libraries:" >&2
    echo "$missing" >&2
    status=1
  fi
done

# The server's default web root: bin/../share/bailando/web (the gateway serves it at /).
for page_file in index.html app.js vendor/three/build/three.module.js vendor/three/build/three.core.js; do
  if [ ! -f "/usr/local/share/bailando/web/$page_file" ]; then
    echo "check-runtime: the web page's $page_file is missing from /usr/local/share/bailando/web" >&2
    status=1
  fi
done

# Resolve the libraries the way the loader does for libtorch_cpu, then follow the alternatives
# symlinks to the file that is really mapped.
torch_cpu=$(ldd /usr/local/bin/bailando-server | awk '$1 ~ /^libtorch_cpu\.so/ {print $3}')
if [ -z "$torch_cpu" ]; then
  echo "check-runtime: bailando-server does not load libtorch_cpu" >&2
  exit 1
fi
for lib in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
  path=$(ldd "$torch_cpu" | awk -v lib="$lib" '$1 == lib {print $3}')
  real=$(readlink -f "$path" 2>/dev/null || true)
  case "$real" in
    */openblas-openmp/*) echo "check-runtime: libtorch_cpu $lib -> $real" ;;
    *)
      echo "check-runtime: libtorch_cpu $lib resolves to '${real:-nothing}', expected openblas-openmp" >&2
      status=1
      ;;
  esac
done
exit "$status"
