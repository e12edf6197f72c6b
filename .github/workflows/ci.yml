# Runs .ci/run on every pull request -- the tests, then the smoke pipeline in a temporary copy
# diffed against the committed smoke results (reports/smoke/) -- and posts the markdown diff as a
# PR comment with the GitHub CLI. The job fails when .ci/run fails (tests, or a smoke metric that
# moved without reports/smoke/ being updated in the same commit; see ci/verdict.py).
name: ci
on:
  pull_request:

permissions:
  contents: read
  pull-requests: write

jobs:
  ci:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Tests and smoke diff (.ci/run)
        run: bash .ci/run
      - name: Comment the smoke diff on the pull request
        if: always()
        continue-on-error: true  # e.g. PRs from forks get a read-only GITHUB_TOKEN
        env:
          GH_TOKEN: ${{ secrets.GITHUB_TOKEN }}
          PR: ${{ github.event.pull_request.number }}
        run: |
          body=reports/diff/ci/smoke.md  # written by .ci/run (ci/smoke.py check)
          if [ -f "$body" ]; then
            gh pr comment "$PR" --repo "$GITHUB_REPOSITORY" --body-file "$body"
          else
            echo "no $body (the tests failed before the smoke run?); nothing to post"
          fi
