import { describe, expect, it } from 'vitest';
import { activeNode, diffMark, EC_COLORS, edgeId, layoutInput, eventWords, type Policy } from '../src/graph';

const puzzle: Policy = {
  start: 'p1',
  nodes: ['free_space', 'plane', 'translation', 'rotation', 'translation', 'rotation', 'translation'].map(
    (kind, i) => ({
      id: `p${i + 1}`,
      kind,
      expected_event: i === 6 ? 'done' : i % 2 === 0 ? 'making_contact' : 'breaking_contact',
    }),
  ),
  edges: Array.from({ length: 6 }, (_, i) => ({
    from: `p${i + 1}`,
    to: `p${i + 2}`,
    on: i % 2 === 0 ? 'making_contact' : 'breaking_contact',
  })),
};

describe('the policy graph layout input', () => {
  it('has a node per policy node sized to its words and an edge labelled per transition', () => {
    const { graph, dangling } = layoutInput(puzzle);
    expect(graph.nodes).toHaveLength(7);
    expect(graph.edges).toHaveLength(6);
    expect(dangling).toEqual([]);
    expect(graph.options.rankdir).toBe('TB');
    const p2 = graph.nodes[1];
    expect(p2.lines).toEqual(['p2 · plane', 'until the contact breaks']);
    expect(p2.width).toBeGreaterThanOrEqual(p2.lines[1].length * 6);
    expect(graph.edges[0]).toMatchObject({
      id: 'p1 -making_contact-> p2',
      from: 'p1',
      to: 'p2',
      label: 'a new contact',
    });
    expect(graph.edges[0].labelWidth).toBeGreaterThan(50);
    for (const n of puzzle.nodes) expect(EC_COLORS[n.kind]).toMatch(/^#/);
  });

  it('leaves out an edge to a node that is not there, and says which', () => {
    const p = { ...puzzle, edges: [...puzzle.edges, { from: 'p7', to: 'p9', on: 'done' }] };
    const { graph, dangling } = layoutInput(p);
    expect(graph.edges).toHaveLength(6);
    expect(dangling).toEqual(['p7 -done-> p9']);
  });

  it('marks what a new version added or changed, and lights the running node', () => {
    const diff = {
      nodes_added: ['p2b'],
      nodes_removed: [],
      nodes_changed: { p2: ['params'] },
      edges_added: ['p2 -making_contact-> p2b'],
      edges_removed: [],
    };
    expect(diffMark(diff, 'p2b')).toBe('added');
    expect(diffMark(diff, 'p2')).toBe('changed');
    expect(diffMark(diff, 'p3')).toBeNull();
    expect(diffMark(diff, edgeId({ from: 'p2', to: 'p2b', on: 'making_contact' }), true)).toBe('added');
    expect(diffMark(null, 'p2')).toBeNull();
    expect(activeNode(puzzle, 0, true)).toBe('p1');
    expect(activeNode(puzzle, 3, true)).toBe('p4');
    expect(activeNode(puzzle, 7, true)).toBe('p7');
    expect(activeNode(puzzle, 3, false)).toBeNull();
  });

  it('says events in words', () => {
    expect(eventWords('BreakingContact')).toBe('the contact breaks');
    expect(eventWords('making_contact')).toBe('a new contact');
    expect(eventWords(undefined)).toBe('—');
  });
});
