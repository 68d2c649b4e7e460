#!/bin/sh
# shoal-backup.sh — one dated online backup of the Shoal database, and the oldest ones
# removed so that KEEP remain. shoald takes the copy with SQLite's online backup (the
# server keeps running) into a temporary file and renames it, so a backup file is either
# whole or absent. Run daily by shoal-backup.timer; by hand:
#   shoal-backup.sh [DB [DIR [KEEP]]]   (defaults /var/lib/shoal/shoal.db,
#                                         /var/lib/shoal/backups, 14)
set -eu
db=${1:-${SHOAL_DB:-/var/lib/shoal/shoal.db}}
dir=${2:-${SHOAL_BACKUP_DIR:-/var/lib/shoal/backups}}
keep=${3:-${SHOAL_BACKUP_KEEP:-14}}
case $keep in '' | *[!0-9]* | 0) echo "shoal-backup: KEEP must be a positive integer, got \"$keep\"" >&2; exit 2 ;; esac
shoald=$(dirname "$0")/shoald

mkdir -p "$dir"
out="$dir/shoal-$(date -u +%Y-%m-%d).db"
"$shoald" backup --db "$db" "$out"
echo "shoal-backup: $out ($(stat -c %s "$out") bytes)"

# the names sort by date (as the glob expands them): all but the newest $keep go
for f in "$dir"/shoal-????-??-??.db; do [ -e "$f" ] && printf '%s\n' "$f"; done | head -n "-$keep" | while read -r old; do
    rm -f -- "$old"
    echo "shoal-backup: removed $old"
done
