/* The one JavaScript style of assets/ (and of this file), checked by `bin/test` before pytest.
   ESLint and its plug-ins are pinned in lint/package-lock.json and installed by
   `bin/setup --dev` into the git-ignored .cache/eslint/ (not a node_modules/ here), so they
   are required from there.

   Each asset is a classic browser script (Dash adds it to the page): one IIFE in strict
   mode, const/let, double quotes, semicolons, two-space indent, lines of at most 100
   characters (as ruff's), braces around every body ("{ return; }" may stay on one line). */
"use strict";
const path = require("node:path");
const {createRequire} = require("node:module");

const tools = createRequire(path.join(__dirname, ".cache", "eslint", "package.json"));
const js = tools("@eslint/js");
const globals = tools("globals");
const stylistic = tools("@stylistic/eslint-plugin");

module.exports = [
  {ignores: [".cache/", ".venv/", ".venv-load/", "build/", "bench-results/"]},
  js.configs.recommended,
  {
    files: ["assets/**/*.js"],
    languageOptions: {
      ecmaVersion: 2022,
      sourceType: "script",
      globals: {
        ...globals.browser,
        // state_sync.js is also loaded by node in tests/ui/panels/test_state_sync.py
        module: "readonly",
      },
    },
  },
  {
    files: ["eslint.config.js"],
    languageOptions: {ecmaVersion: 2022, sourceType: "commonjs", globals: globals.node},
  },
  {
    files: ["**/*.js"],
    plugins: {"@stylistic": stylistic},
    linterOptions: {reportUnusedDisableDirectives: "error"},
    rules: {
      "strict": ["error", "safe"],
      "no-var": "error",
      "prefer-const": "error",
      "eqeqeq": ["error", "always"],
      "curly": ["error", "all"],
      "no-implicit-globals": "error",
      "no-unused-vars": ["error", {args: "after-used", argsIgnorePattern: "^_",
                                   caughtErrors: "none"}],
      "@stylistic/quotes": ["error", "double", {avoidEscape: true}],
      "@stylistic/semi": ["error", "always"],
      "@stylistic/indent": ["error", 2, {SwitchCase: 1, ignoredNodes: [
        // a continuation line may align with its opening bracket or operand
        "CallExpression > *", "NewExpression > *", "ArrayExpression > *",
        "ObjectExpression > *", "ConditionalExpression > *", "LogicalExpression > *",
        "BinaryExpression > *", "VariableDeclarator > *", "ReturnStatement > *",
      ]}],
      "@stylistic/max-len": ["error", {code: 100, ignoreUrls: true}],
      "@stylistic/brace-style": ["error", "1tbs", {allowSingleLine: true}],
      "@stylistic/comma-dangle": ["error", "only-multiline"],
      "@stylistic/comma-spacing": "error",
      "@stylistic/key-spacing": "error",
      "@stylistic/keyword-spacing": "error",
      "@stylistic/space-infix-ops": "error",
      "@stylistic/space-before-blocks": "error",
      "@stylistic/space-before-function-paren": ["error",
        {anonymous: "always", named: "never", asyncArrow: "always"}],
      "@stylistic/object-curly-spacing": ["error", "never"],
      "@stylistic/array-bracket-spacing": ["error", "never"],
      "@stylistic/arrow-parens": ["error", "as-needed"],
      "@stylistic/arrow-spacing": "error",
      "@stylistic/no-trailing-spaces": "error",
      "@stylistic/eol-last": "error",
      "@stylistic/no-multiple-empty-lines": ["error", {max: 1}],
    },
  },
];
