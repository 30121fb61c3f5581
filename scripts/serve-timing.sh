#!/usr/bin/env bash
# Times every page of `lamarck serve` on one database: each page is requested 5 times over
# loopback and the fastest, median and slowest wall times (curl's time_total) are printed, as a
# Markdown table. The pages are those of run RUN (default 1): the study (with each
# environment's compare view), the compare view of RUN's environment (default, and smoothed
# with every run's line), the run, its last stored generation, that generation's best robot
# (whose ancestry reaches generation 0), the robot's best-trial replay (first: rendered; then:
# cached) and its GIF, two downloads, and the SQL page's examples.
#
#   scripts/serve-timing.sh DB [RUN]
set -euo pipefail
cd "$(dirname "$0")/.."
db=${1:?usage: scripts/serve-timing.sh DB [RUN]}
run=${2:-1}
lamarck=target/release/lamarck
[ -x "$lamarck" ] || cargo build --release --quiet

log=$(mktemp)
"$lamarck" serve --db "$db" --bind 127.0.0.1:0 2>"$log" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -f "$log"' EXIT
addr=
for _ in $(seq 100); do
    addr=$(grep -o 'http://[0-9.:]*' "$log" | head -n 1 | sed 's|http://||') && [ -n "$addr" ] && break
    kill -0 "$pid" 2>/dev/null || { cat "$log" >&2; exit 1; }
    sleep 0.1
done
[ -n "$addr" ] || { echo "serve did not start" >&2; cat "$log" >&2; exit 1; }

# The first cell of a one-row SQL answer (its CSV download's second line).
value() {
    curl -s -G "http://$addr/sql" --data db=0 --data format=csv --data-urlencode "q=$1" |
        sed -n 2p | cut -d, -f1
}
gen=$(value "SELECT max(generation) FROM robots WHERE run_id = $run")
robot=$(value "SELECT id FROM robots WHERE run_id = $run AND generation = $gen ORDER BY fitness DESC LIMIT 1")
# The environment is the condition's name after learner and inheritance.
env=$(value "SELECT condition FROM runs WHERE id = $run" | cut -d- -f3-)
runs=$(value "SELECT count(*) FROM runs")
echo "database $db ($(du -h "$db" | cut -f1), $runs runs), run $run, generation $gen, robot $robot, environment $env"

# Prints the fastest, median and slowest of 5 requests of $1 (ms) with its status code.
timed() {
    local label=$1 url=$2 times=() code
    for _ in 1 2 3 4 5; do
        read -r code t < <(curl -s -o /dev/null -w '%{http_code} %{time_total}\n' "http://$addr$url")
        times+=("$t")
    done
    printf '%s\n' "${times[@]}" | sort -g | awk -v l="$label" -v c="$code" \
        '{ a[NR] = $1 * 1000 } END { printf "| %s | %s | %.1f | %.1f | %.1f |\n", l, c, a[1], a[3], a[5] }'
}

echo
echo "| page | status | fastest ms | median ms | slowest ms |"
echo "| --- | --- | --- | --- | --- |"
timed "study \`/\` (runs, and each environment's compare view)" "/"
timed "compare view \`/compare/$env\`" "/compare/$env"
timed "compare view, smoothed, every run's line" "/compare/$env?lines=smoothed&runs=1"
timed "study runs table as CSV" "/?format=csv&table=runs"
timed "run \`/db/0/run/$run\`" "/db/0/run/$run"
timed "generation \`/db/0/run/$run/gen/$gen\`" "/db/0/run/$run/gen/$gen"
timed "robot \`/db/0/robot/$robot\`" "/db/0/robot/$robot"
first=$(curl -s -o /dev/null -w '%{time_total}' "http://$addr/db/0/robot/$robot/replay/best")
awk -v t="$first" 'BEGIN { printf "| replay of the best trial, first request (rendered) | 200 | %.1f | %.1f | %.1f |\n", t * 1000, t * 1000, t * 1000 }'
timed "replay of the best trial, cached" "/db/0/robot/$robot/replay/best"
first=$(curl -s -o /dev/null -w '%{time_total}' "http://$addr/db/0/robot/$robot/replay/best.gif")
awk -v t="$first" 'BEGIN { printf "| replay of the best trial as GIF (rendered) | 200 | %.1f | %.1f | %.1f |\n", t * 1000, t * 1000, t * 1000 }'
timed "genome as JSON" "/db/0/robot/$robot/genome.json"
n=0
while IFS= read -r q; do
    n=$((n + 1))
    enc=$(printf '%s' "$q" | od -An -tx1 | tr -d ' \n' | sed 's/\(..\)/%\1/g')
    timed "SQL example $n" "/sql?db=0&q=$enc"
done < <(printf '%s\n' \
    "SELECT generation, mean_fitness FROM generations WHERE run_id = 1" \
    "WITH RECURSIVE ancestry(id, depth) AS (SELECT id, 0 FROM (SELECT id FROM robots WHERE run_id = 1 ORDER BY generation DESC, fitness DESC LIMIT 1) UNION ALL SELECT r.parent_id, a.depth + 1 FROM ancestry a JOIN robots r ON r.id = a.id WHERE r.parent_id IS NOT NULL) SELECT a.depth, r.id, r.generation, r.slot, r.body, r.fitness, r.before_fitness FROM ancestry a JOIN robots r ON r.id = a.id ORDER BY a.depth" \
    "SELECT c.id AS robot, c.generation, t.idx AS trial, s.fitness AS on_parent, t.fitness AS on_offspring, t.fitness - s.fitness AS gain FROM trials t JOIN trials s ON s.id = t.source_trial_id JOIN robots c ON c.id = t.robot_id WHERE t.fitness > s.fitness ORDER BY gain DESC LIMIT 20" \
    "SELECT ru.condition, r.generation, count(DISTINCT r.run_id) AS runs, avg(r.fitness) AS mean_fitness, avg(r.before_fitness) AS mean_before FROM robots r JOIN runs ru ON ru.id = r.run_id GROUP BY ru.condition, r.generation ORDER BY ru.condition, r.generation")
