// How an arm is on the hand, as the HUD says it and the scene draws it: on the hand, attached
// at the nearest pose the arm can take (the hand's ghost shows where the hand is), or detached
// and why (the server's reach model, docs/profiles.md).
const DETACH_REASONS: Record<string, string> = {
  beyond_reach: 'beyond its reach',
  near_object: 'it cannot put the gripper there',
  off_the_arm: 'too far from any pose it can take',
  refolding: 'refolding to reach you',
  too_fast: 'your hand is faster than its joints',
};

/**
 * Attached on the hand, attached at the nearest pose it can take (the ghost shows the hand),
 * at rest with the hand (resting at the person's side: the arm need not be on it), or
 * detached and why.
 */
export function armVerdict(a: { attached: boolean; reason: string | null; error: number; resting?: boolean }): string {
  if (!a.attached) return `DETACHED (${DETACH_REASONS[a.reason ?? ''] ?? a.reason ?? 'unknown'})`;
  if (a.error <= GHOST_FROM) return 'attached';
  return a.resting ? 'attached, at rest' : 'attached, as near as it can';
}

/** m: an attached gripper further than this from the hand shows the hand's ghost */
export const GHOST_FROM = 0.02;
