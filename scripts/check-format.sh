#!/usr/bin/env bash
# Fails (exit 1, listing the files) when a C++ file of the work tree differs from what clang-format makes
# of it with the repository's .clang-format. `scripts/check-format.sh --fix` rewrites them.
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT=${CLANG_FORMAT:-clang-format}
if ! command -v "$CLANG_FORMAT" >/dev/null; then
  echo "check-format: $CLANG_FORMAT not found (scripts/install-deps.sh installs clang-format)" >&2
  exit 1
fi
# Tracked and new (not ignored) files; a file deleted in the work tree is skipped.
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cc' '*.h' |
  sort -u | while read -r f; do [ -f "$f" ] && echo "$f"; done)
if [ "${1:-}" = "--fix" ]; then
  "$CLANG_FORMAT" -i "${files[@]}"
  exit 0
fi
# One clang-format process for the whole tree (a few seconds); it names every file it would change.
if ! report=$("$CLANG_FORMAT" --dry-run --Werror "${files[@]}" 2>&1); then
  echo "check-format: these files are not clang-formatted (scripts/check-format.sh --fix):" >&2
  grep -oE '^[^:]+:[0-9]+:[0-9]+: error' <<<"$report" | cut -d: -f1 | sort -u | sed 's/^/  /' >&2
  exit 1
fi
