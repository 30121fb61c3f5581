#!/usr/bin/env bash
# Runs a replication set one task (one run) per database, as a job array would, and commits
# nothing itself but leaves, for every finished task, the values its analysis needs under
# ${DOCS:-docs/$SET}/tasks/ (small CSVs, committed by the caller as tasks finish).
#
# Why: a set that takes more than one session of background time must not depend on the
# machine keeping its databases. Session 10 found /work/exp gone with the first 164
# generations of experiment 7; with one database per task a lost machine loses at most the
# running task, and the committed per-task values (the runs CSVs of every declared measure and
# the run's own report.csv curve) are what `lamarck recompute` and the figures need. When every
# task has its values, the end of this script merges the task databases (`lamarck merge`, the
# same rows a single `lamarck run` writes: ids are derived from natural keys) and hands over to
# scripts/replicate.sh for the set's figures and tables, then writes ${DOCS}/finished.txt, the
# mark that the set is drawn (scripts/background.sh skips a set that has it).
#
#   SET=replication4-crossover BIN=/work/exp/bin/lamarck-980df22 OUT=/work/exp/replication4-crossover \
#     NICE=10 THREADS=1 LAST=4 scripts/replicate-tasks.sh
#
# Tasks run repetition by repetition (every condition of every file of repetition 0, then 1,
# ...), so a partial set is balanced. A task whose values are already under tasks/ is skipped,
# an unfinished task database is resumed. STOP_AFTER=n stops after n tasks. A task whose values
# are committed but whose database was lost with a machine is run again before the merge, and
# its new values must equal the committed ones byte for byte (else exit 1, nothing merged).
# VALUES_ONLY=1 stops once every task has its values, before those reruns and the merge.
set -euo pipefail
cd "$(dirname "$0")/.."
set_name=${SET:?SET names a folder of scenarios/}
out=${OUT:-$set_name}
docs=${DOCS:-docs/$set_name}
bin=${BIN:?BIN is the one binary every database of the set comes from}
last=${LAST:-3}
mkdir -p "$out/tasks" "$docs/tasks"

# Every (repetition, file, task index) of the set, repetition-major.
plan=$(for f in scenarios/"$set_name"/*.toml; do
    "$bin" tasks "$f" | awk -v f="$f" '!/^#/ { print $4, f, $1 }'
done | sort -k1,1n -k2,2 -k3,3n)

# The four runs CSVs of every declared measure, of databases $2..., into folder $1.
measures=(fitness fitness-by-goal before-best-inherited before-trial0)
runs_csvs() {
    local dir=$1
    shift
    "$bin" compare --db "$@" --last "$last" --runs "$dir/runs-fitness.csv" > /dev/null
    "$bin" compare --db "$@" --last "$last" --by-goal --runs "$dir/runs-fitness-by-goal.csv" > /dev/null
    "$bin" compare --db "$@" --last "$last" --measure before --runs "$dir/runs-before-best-inherited.csv" > /dev/null
    "$bin" compare --db "$@" --last "$last" --measure before-trial0 --runs "$dir/runs-before-trial0.csv" > /dev/null
}

# Runs task $3 of file $2 into database $1 (resuming it) and writes its values to folder $4.
task_values() {
    local db=$1 f=$2 task=$3 dir=$4 tmp
    nice -n "${NICE:-0}" "$bin" run "$f" --db "$db" --task-index "$task" ${THREADS:+--threads "$THREADS"}
    tmp=$(mktemp -d)
    runs_csvs "$tmp" "$db"
    "$bin" report --db "$db" --out "$tmp/report" > /dev/null
    mkdir -p "$dir"
    cp "$tmp"/runs-*.csv "$dir/"
    cp "$tmp/report/report.csv" "$dir/report.csv"
    rm -rf "$tmp"
}

done_now=0
while read -r rep f task; do
    name=$(basename "$f" .toml)
    id=$(printf '%s-task%02d' "$name" "$task")
    [ -f "$docs/tasks/$id/report.csv" ] && continue
    echo "== $id (repetition $rep) $(date -u +%T)"
    task_values "$out/tasks/$id.db" "$f" "$task" "$docs/tasks/$id"
    done_now=$((done_now + 1))
    if [ -n "${STOP_AFTER:-}" ] && [ "$done_now" -ge "$STOP_AFTER" ]; then
        echo "== stopped after $done_now tasks"
        exit 0
    fi
done <<< "$plan"

# Every task has its values, and with them every declared test: the set's runs CSVs are its
# tasks' rows, each under its file's database name, as `compare --runs` over the merged
# databases writes them (checked after the merge, before the figures). `lamarck recompute`
# reads only these.
for m in "${measures[@]}"; do
    {
        any=("$docs"/tasks/*/runs-"$m".csv)
        head -n 1 "${any[0]}"
        for f in scenarios/"$set_name"/*.toml; do
            name=$(basename "$f" .toml)
            for dir in "$docs/tasks/$name"-task*/; do
                tail -n +2 "$dir/runs-$m.csv" | awk -F, -v OFS=, -v db="$name.db" '{ $1 = db; print }'
            done
        done
    } > "$docs/runs-$m.csv.tmp"
    mv "$docs/runs-$m.csv.tmp" "$docs/runs-$m.csv"
done

# VALUES_ONLY=1 stops here: what follows makes again the databases an earlier machine lost,
# which only the figures, the audit and the fixed-robot analysis need, so
# scripts/background.sh runs it after every set's new tasks.
if [ -n "${VALUES_ONLY:-}" ]; then
    echo "== every task of $set_name has its values; reruns, merge and figures are left for a run without VALUES_ONLY"
    exit 0
fi

# A task database lost with an earlier machine is made again for the figures, and must give
# the values committed for it.
while read -r rep f task; do
    id=$(printf '%s-task%02d' "$(basename "$f" .toml)" "$task")
    db="$out/tasks/$id.db"
    [ -f "$db" ] && ! [ -f "$db.rerun" ] && continue
    echo "== $id: its database is not here; running it again (repetition $rep) $(date -u +%T)"
    touch "$db.rerun"
    again=$(mktemp -d)
    task_values "$db" "$f" "$task" "$again"
    if ! diff -r "$again" "$docs/tasks/$id" > /dev/null; then
        echo "== $id: the rerun's values differ from the committed ones in $docs/tasks/$id (kept in $again); not merging" >&2
        exit 1
    fi
    rm -rf "$again" "$db.rerun"
done <<< "$plan"

# Merge the task databases into one per file and draw the set's report. Into a scratch file
# first, so that a merge cut short leaves no half-merged database that would pass for done.
for f in scenarios/"$set_name"/*.toml; do
    name=$(basename "$f" .toml)
    [ -f "$out/$name.db" ] && continue
    rm -f "$out/$name.db.partial"
    "$bin" merge "$out/$name.db.partial" "$out/tasks/$name"-task*.db
    mv "$out/$name.db.partial" "$out/$name.db"
done
# The merged databases must give the rows the tasks' values gave, before hours of figures are
# drawn from them (scripts/replicate.sh writes the same files again from the merged databases).
merged=$(mktemp -d)
runs_csvs "$merged" "$out"/*.db
for m in "${measures[@]}"; do
    if ! diff <(sort "$docs/runs-$m.csv") <(sort "$merged/runs-$m.csv") > /dev/null; then
        echo "== runs-$m.csv of the merged databases (in $merged) differs from the tasks' committed rows; not drawing $set_name" >&2
        exit 1
    fi
done
rm -rf "$merged"
SET=$set_name BIN=$bin OUT=$out DOCS=$docs LAST=$last scripts/replicate.sh
# The drawn per-generation curves must be the tasks' committed ones too (scripts/crossover.py
# may have read them from the tasks before the merge, through scripts/tasks_report.py).
if command -v python3 > /dev/null && ! python3 scripts/tasks_report.py "$docs" --check "$docs/report.csv"; then
    echo "== $docs/report.csv differs from the tasks' committed curves; not marking $set_name drawn" >&2
    exit 1
fi
echo "drawn $(date -u +%F) by $bin from $(ls "$out"/tasks/*.db | wc -l) task databases" > "$docs/finished.txt"
