#!/usr/bin/env bash
# tests/layout.sh — the include direction of the tree (README, "Layout"):
#   engine/  ← runtime/ ← {server/, cli/},   engine/ ← db/ ← server/
# engine/ includes nothing outside itself (and no I/O library); runtime/ only engine/;
# db/ only engine/; cli/ never server/ or db/; server/ never cli/. Run from the top of
# the tree; exit 1 and one line per crossing when an include breaks the rule.
set -uo pipefail
cd "$(dirname "$0")/.."

allowed() { # folder → the folders its quoted includes may name
    case "$1" in
    engine) echo "engine" ;;
    runtime) echo "engine runtime" ;;
    db) echo "engine db" ;;
    cli) echo "engine runtime cli" ;;
    server) echo "engine runtime db server" ;;
    esac
}

bad=0
checked=0
for dir in engine runtime db cli server; do
    ok=" $(allowed "$dir") "
    for f in "$dir"/*.[ch]; do
        [ -e "$f" ] || continue
        while IFS=: read -r line inc; do
            checked=$((checked + 1))
            target=$(realpath -m --relative-to=. "$dir/$inc")
            top=${target%%/*}
            [ "$target" = "$top" ] && top=. # a file at the top of the tree
            if [[ "$ok" != *" $top "* ]]; then
                echo "layout: $f:$line includes \"$inc\" ($top/): $dir/ may include only $(allowed "$dir" | sed 's#\([a-z]\+\)#\1/#g')"
                bad=1
            fi
        done < <(grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$f" | sed 's/^\([0-9]*\):.*"\(.*\)".*/\1:\2/')
    done
done
# the engine does no I/O and has no threads: none of the server's libraries in it
if grep -n '#[[:space:]]*include[[:space:]]*<\(sqlite3\|microhttpd\|libwebsockets\|pthread\|mpi\)\.h>' engine/*.[ch]; then
    echo "layout: engine/ includes an I/O or thread library (above): it belongs in runtime/, db/ or server/"
    bad=1
fi
if [ "$bad" = 0 ]; then
    echo "layout: $checked quoted includes in engine/ runtime/ db/ cli/ server/ point the allowed way"
fi
exit "$bad"
