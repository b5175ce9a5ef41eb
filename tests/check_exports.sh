#!/bin/sh
# Fails if libhandshape.so exports any dynamic symbol that is not hs_*.
lib="$1"
[ -f "$lib" ] || { echo "no library at $lib"; exit 1; }
bad=$(nm -D --defined-only "$lib" | awk '{print $3}' | grep -v '^hs_' | grep -v '^$')
if [ -n "$bad" ]; then
  echo "non-hs_ symbols exported:"; echo "$bad" | head -20; exit 1
fi
n=$(nm -D --defined-only "$lib" | awk '{print $3}' | grep -c '^hs_')
if [ "$n" -lt 10 ]; then echo "only $n hs_ symbols exported"; exit 1; fi
echo "ok: $n hs_ symbols, nothing else"
