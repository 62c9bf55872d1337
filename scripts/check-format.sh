#!/bin/sh
# The C sources are formatted as .clang-format says (clang-format 14, Debian 12's). Lists the
# files that are not and exits 1; `scripts/check-format.sh --fix` formats them in place.
set -eu
cd "$(dirname "$0")/.."
files=$(git ls-files '*.c' '*.h')
if [ "${1:-}" = --fix ]; then
  echo "$files" | xargs clang-format -i
  exit 0
fi
bad=""
for f in $files; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad="$bad $f"
done
if [ -n "$bad" ]; then
  echo "not formatted as .clang-format says (scripts/check-format.sh --fix formats them):"
  for f in $bad; do echo "  $f"; done
  exit 1
fi
echo "format: $(echo "$files" | wc -l) files as .clang-format says"
