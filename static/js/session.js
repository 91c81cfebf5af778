// What several pages say about a study session: its next step in words, and the participant token
// the server showed once when the session started (kept in this tab for the link and QR code).

const TOKEN_PREFIX = "neckstudy.participant-token.";

export function rememberParticipantToken(sessionId, participantToken) {
  sessionStorage.setItem(TOKEN_PREFIX + sessionId, participantToken);
}

export const participantToken = (sessionId) => sessionStorage.getItem(TOKEN_PREFIX + sessionId);

export const taskName = (task) => (task ? task.replaceAll("_", " ") : "");

/** "rapid search: comparison 2, trial B (pending)", "answer comparison 1", "finished". */
export function stepText(step) {
  if (step.kind === "finished") return "finished";
  if (step.kind === "answer") return `${taskName(step.task)}: answer for comparison ${step.comparison.index + 1}`;
  const t = step.trial;
  const what = t.kind === "familiarization" ? "familiarization" : `comparison ${(step.comparison?.index ?? 0) + 1}, trial ${t.label ?? ""}`;
  return `${taskName(step.task)}: ${what} (${t.status})`;
}
