#!/usr/bin/env bash
# Print the path of a working Python 3.12 interpreter: PATH first, then pyenv.
# Exit 1 with one line on stderr if there is none.
check() { "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' >/dev/null 2>&1; }
for cand in python3.12 python3 python; do
  p=$(command -v "$cand" 2>/dev/null) || continue
  if check "$p"; then echo "$p"; exit 0; fi
done
root=$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")
for p in $(ls -d "$root"/versions/3.12.*/bin/python3.12 2>/dev/null | sort -V -r); do
  if check "$p"; then echo "$p"; exit 0; fi
done
echo "error: no Python 3.12 interpreter found (looked on PATH and in pyenv); install Python 3.12 and retry" >&2
exit 1
