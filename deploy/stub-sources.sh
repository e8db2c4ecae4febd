#!/bin/sh
# Usage: deploy/stub-sources.sh MANIFEST...
#
# For the Dockerfile's dependency layer: creates a stub source file for every target
# that the given Cargo manifests declare or that Cargo would look for by default
# (lib, [[bin]], [[bench]], [[example]], [[test]]), so that `cargo build` can load
# the workspace with only the manifests copied and compile every dependency. Prints
# the files it created, so that they can be removed before the real sources are
# copied in.
set -eu
for manifest in "$@"; do
    dir=$(dirname "$manifest")
    awk '
        function flush() {
            if (kind == "") return
            if (path == "") {
                if (kind == "lib") path = "src/lib.rs"
                else if (kind == "bin") path = "src/bin/" name ".rs"
                else if (kind == "bench") path = "benches/" name ".rs"
                else if (kind == "example") path = "examples/" name ".rs"
                else if (kind == "test") path = "tests/" name ".rs"
            }
            print path
            kind = ""; name = ""; path = ""
        }
        /^\[/ {
            flush()
            if ($0 ~ /^\[lib\]/) kind = "lib"
            else if ($0 ~ /^\[\[bin\]\]/) kind = "bin"
            else if ($0 ~ /^\[\[bench\]\]/) kind = "bench"
            else if ($0 ~ /^\[\[example\]\]/) kind = "example"
            else if ($0 ~ /^\[\[test\]\]/) kind = "test"
            next
        }
        kind != "" && /^name[ \t]*=/ { split($0, q, "\""); name = q[2] }
        kind != "" && /^path[ \t]*=/ { split($0, q, "\""); path = q[2] }
        END { flush(); print "src/lib.rs"; print "src/main.rs" }
    ' "$manifest" | sort -u | while read -r target; do
        file="$dir/$target"
        if [ ! -e "$file" ]; then
            mkdir -p "$(dirname "$file")"
            echo 'fn main() {}' > "$file"
            echo "$file"
        fi
    done
done
