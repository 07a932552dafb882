#!/usr/bin/env bash
# Fails when a C++ file of the project is not formatted by the committed .clang-format (Debian's
# clang-format 14). scripts/test.sh runs it first; `scripts/check_format.sh --fix` formats in place.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cc' '*.h' '*.cpp' '*.hpp')
if [[ "${1:-}" == "--fix" ]]; then
  clang-format -i "${files[@]}"
  exit 0
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! clang-format --dry-run -Werror "${files[@]}" 2>"$log"; then
  head -40 "$log" >&2
  n=$(grep -c "error:" "$log" || true)
  echo "check_format: $n places differ from .clang-format (scripts/check_format.sh --fix formats them)" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files formatted as .clang-format says"
