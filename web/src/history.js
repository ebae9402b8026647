// Undo / redo over whole documents (React Flow leaves undo to the application). Each
// edit is one step; a drag is one step when it ends.
import { useCallback, useReducer } from 'react';

const LIMIT = 200;

function reducer(state, action) {
  switch (action.kind) {
    case 'commit': {
      // An edit is a function of the present document, so quick edits never see a stale one.
      const doc = typeof action.edit === 'function' ? action.edit(state.present) : action.edit;
      if (doc === state.present || doc == null) return state;
      return { past: [...state.past, state.present].slice(-LIMIT), present: doc, future: [] };
    }
    case 'reset':
      return { past: [], present: action.doc, future: [] };
    case 'undo':
      if (!state.past.length) return state;
      return { past: state.past.slice(0, -1), present: state.past[state.past.length - 1], future: [state.present, ...state.future] };
    case 'redo':
      if (!state.future.length) return state;
      return { past: [...state.past, state.present], present: state.future[0], future: state.future.slice(1) };
    default:
      return state;
  }
}

export function useHistory(initial) {
  const [state, dispatch] = useReducer(reducer, { past: [], present: initial, future: [] });
  return {
    doc: state.present,
    canUndo: state.past.length > 0,
    canRedo: state.future.length > 0,
    commit: useCallback((edit) => dispatch({ kind: 'commit', edit }), []),
    reset: useCallback((doc) => dispatch({ kind: 'reset', doc }), []),
    undo: useCallback(() => dispatch({ kind: 'undo' }), []),
    redo: useCallback(() => dispatch({ kind: 'redo' }), []),
  };
}
