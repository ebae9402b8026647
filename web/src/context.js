// What the canvas's components need from the editor, without prop drilling.
import { createContext } from 'react';

export const EditorContext = createContext({
  canConnect: () => false,
  selectPreview: () => {},
  setComment: () => {},
  files: [],
});
